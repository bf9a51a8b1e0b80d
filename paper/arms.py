"""What arm a training run belongs to: the ``arm`` column of an experiment's results.

An arm is what a run was launched as, minus what only says where and how it was watched:
the experiment preset it was launched with (``experiment=<name>``; ``base`` without one),
its other command-line overrides sorted (``seed``, ``hydra.*``, ``plot``, ``progress``,
``artifacts_dir``, ``logger`` and the other :data:`BOOKKEEPING` keys left out), and ``#``
with a short hash of its training config (:func:`config_hash`: the run's resolved config
with the seed and the bookkeeping keys dropped). Two runs whose configs differ in any
training key never share an arm, even where their command lines read the same (a preset
that changed between them); two runs launched the same way with the same config always do.

Rows collected before the column existed (their run folders gone) get a
:func:`legacy_arm`: ``legacy #`` and a hash of the setting columns they recorded, so rows
that differ in any recorded column stay apart and rows the tables pooled stay pooled.

Light to import: no torch, no Hydra.

Examples:
    >>> config = {"env": {"name": "FetchPush"}, "seed": 1, "progress": False}
    >>> arm = arm_name(["experiment=fetch_push_prior", "seed=1", "progress=false"], config)
    >>> arm.split(" #")[0], len(arm.split(" #")[1])
    ('fetch_push_prior', 8)
    >>> arm == arm_name(["seed=2", "experiment=fetch_push_prior"], {**config, "seed": 2})
    True
    >>> arm_name(["experiment=fetch_push_prior", "total_env_steps=600"], config).split(" #")[0]
    'fetch_push_prior total_env_steps=600'
    >>> legacy_arm({"env.name": "FetchPush", "algo.prior": "learned"}).startswith("legacy #")
    True
"""

from __future__ import annotations

import copy
import hashlib
import json
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = [
    "ARM_COLUMN",
    "BOOKKEEPING",
    "HASH_CHARS",
    "LEGACY",
    "NO_PRESET",
    "arm_name",
    "arm_preset",
    "arm_overrides",
    "config_hash",
    "is_bookkeeping",
    "launch_words",
    "legacy_arm",
    "training_config",
]

ARM_COLUMN = "arm"
"""The results column that names each run's arm."""

BOOKKEEPING = (
    "seed",
    "hydra",
    "plot",
    "progress",
    "artifacts_dir",
    "logger",
    "resume",
    "checkpoint_every",
    "device",
    "threads",
)
"""Top-level config keys (and the override keys under them) that say where a run writes,
how it is watched, resumed or run on the machine, not what it trains: left out of an arm's
name and of its config hash. ``hydra`` covers ``hydra.*`` and ``hydra/launcher``."""

HASH_CHARS = 8
"""Hex characters of an arm's config hash."""

NO_PRESET = "base"
"""An arm's preset word for runs launched without ``experiment=``."""

LEGACY = "legacy"
"""The preset word of an arm backfilled from recorded columns (:func:`legacy_arm`)."""


def _key(override: str) -> str:
    """The dotted key an override sets (``+``, ``++`` and ``~`` stripped)."""
    return override.lstrip("+~").split("=", 1)[0].strip()


def is_bookkeeping(key: str) -> bool:
    """Whether the dotted config key (or override key) ``key`` is bookkeeping
    (:data:`BOOKKEEPING`).

    Examples:
        >>> [is_bookkeeping(k) for k in ("seed", "hydra.run.dir", "hydra/launcher", "logger.mode")]
        [True, True, True, True]
        >>> is_bookkeeping("algo.demos.fraction"), is_bookkeeping("seeds")
        (False, False)
    """
    head = key.replace("/", ".").split(".", 1)[0]
    return head in BOOKKEEPING


def launch_words(overrides: Sequence[str]) -> tuple[str, list[str]]:
    """``(preset, overrides)`` of a run's command line: the ``experiment=`` value (else
    :data:`NO_PRESET`) and the other non-bookkeeping overrides, ``+``/``++`` dropped, sorted.

    Examples:
        >>> launch_words(["seed=3", "experiment=x", "+algo.gamma=0.9", "env=FetchPush"])
        ('x', ['algo.gamma=0.9', 'env=FetchPush'])
        >>> launch_words([])
        ('base', [])
    """
    preset, rest = NO_PRESET, []
    for override in overrides:
        key = _key(override)
        if key == "experiment" and "=" in override:
            preset = override.split("=", 1)[1].strip() or NO_PRESET
        elif key and not is_bookkeeping(key):
            rest.append(override.lstrip("+").strip())
    return preset, sorted(rest)


def _plain_numbers(node: Any) -> Any:
    """``node`` with whole floats as ints and tuples as lists, so that ``1`` and ``1.0``
    (a schema's float written by hand) hash alike."""
    if isinstance(node, Mapping):
        return {str(k): _plain_numbers(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_plain_numbers(v) for v in node]
    if isinstance(node, float) and node.is_integer():
        return int(node)
    return node


def _resolved(config: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` with its interpolations (``${action_space.utd_basis}``) resolved; as it is
    where one cannot be (a resolver not registered here)."""
    from omegaconf import OmegaConf

    try:
        return OmegaConf.to_container(OmegaConf.create(dict(config)), resolve=True)  # type: ignore[return-value]
    except Exception:  # noqa: BLE001  (an unknown resolver, a dangling reference)
        return copy.deepcopy(dict(config))


def _get(node: Any, path: str) -> tuple[bool, Any]:
    for part in path.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _set_missing(config: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` to ``value`` where ``config`` lacks it (creating its parents)."""
    *parents, leaf = path.split(".")
    node = config
    for part in parents:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            return  # a value where a group should be: leave the config as it is
        node = child
    node.setdefault(leaf, copy.deepcopy(value))


def _drop(config: dict[str, Any], path: str) -> None:
    *parents, leaf = path.split(".")
    found, node = _get(config, ".".join(parents)) if parents else (True, config)
    if found and isinstance(node, dict):
        node.pop(leaf, None)


def _text(value: Any) -> str:
    return "" if value is None else str(value)


def training_config(
    config: Mapping[str, Any],
    defaults: Mapping[str, Any] | None = None,
    not_applicable: Mapping[str, tuple[str, Any]] | None = None,
) -> dict[str, Any]:
    """What a run trains: ``config`` resolved, without its :data:`BOOKKEEPING` keys.

    Args:
        config: the run's composed config (``.hydra/config.yaml``), in today's layout.
        defaults: ``{dotted path: value}`` a config made before the key existed behaved
            as; filled in where missing, so such a config and one that sets the value hash
            alike (:data:`paper.runs.GROUP_DEFAULTS`).
        not_applicable: ``{dotted path: (other path, value)}``: ``path`` is dropped where
            ``other path`` reads ``value`` (a decoder key of a run without a decoder,
            :data:`paper.runs.NOT_APPLICABLE`).

    Examples:
        >>> training_config({"seed": 3, "a": {"b": 1.0, "c": "${a.b}"}, "logger": {"x": 1}})
        {'a': {'b': 1, 'c': 1}}
        >>> training_config({"a": {}}, defaults={"a.b": 2, "z.y": 0})
        {'a': {'b': 2}, 'z': {'y': 0}}
        >>> primitive = {"s": "primitive", "d": {"e": 5}}
        >>> training_config(primitive, not_applicable={"d.e": ("s", "primitive")})
        {'s': 'primitive', 'd': {}}
    """
    out = {k: v for k, v in _resolved(config).items() if not is_bookkeeping(str(k))}
    for path, value in (defaults or {}).items():
        _set_missing(out, path, value)
    for path, (other, value) in (not_applicable or {}).items():
        found, current = _get(out, other)
        if found and _text(current) == _text(value):
            _drop(out, path)
    return _plain_numbers(out)


def config_hash(config: Mapping[str, Any]) -> str:
    """:data:`HASH_CHARS` hex characters of the SHA-256 of ``config`` as sorted JSON.

    Examples:
        >>> config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})
        True
        >>> config_hash({"a": 1}) == config_hash({"a": 2})
        False
    """
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:HASH_CHARS]


def arm_name(
    overrides: Sequence[str],
    config: Mapping[str, Any],
    defaults: Mapping[str, Any] | None = None,
    not_applicable: Mapping[str, tuple[str, Any]] | None = None,
) -> str:
    """A run's arm: ``"<preset> <overrides...> #<hash>"`` (:func:`launch_words`, and
    :func:`config_hash` of :func:`training_config`; ``defaults`` and ``not_applicable``
    are the latter's)."""
    preset, rest = launch_words(overrides)
    digest = config_hash(training_config(config, defaults, not_applicable))
    return " ".join([preset, *rest]) + f" #{digest}"


def legacy_arm(values: Mapping[str, str]) -> str:
    """The arm of a row collected before the ``arm`` column: ``"legacy #<hash>"`` of its
    recorded setting columns ``values`` (column -> value as written).

    Examples:
        >>> legacy_arm({"a": "1", "b": "x"}) == legacy_arm({"b": "x", "a": "1"})
        True
        >>> legacy_arm({"a": "1"}) == legacy_arm({"a": "2"})
        False
    """
    return f"{LEGACY} #{config_hash({str(k): str(v) for k, v in values.items()})}"


def arm_preset(arm: str) -> str:
    """The preset word of an arm (:data:`NO_PRESET`, :data:`LEGACY` or an experiment).

    Examples:
        >>> arm_preset("fetch_push_demos env=FetchPush #0123abcd"), arm_preset("legacy #00ff00ff")
        ('fetch_push_demos', 'legacy')
    """
    return arm.split(" #", 1)[0].split(" ", 1)[0]


def arm_overrides(arm: str) -> list[str]:
    """The overrides of an arm's name, in order.

    Examples:
        >>> arm_overrides("fetch_push_demos env=FetchPush total_env_steps=600 #0123abcd")
        ['env=FetchPush', 'total_env_steps=600']
    """
    return arm.split(" #", 1)[0].split(" ")[1:]
