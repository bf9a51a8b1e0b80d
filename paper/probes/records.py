"""Recorded results of the macro-length probes, for ``docs/results.md``.

``paper/scripts/critic_probe.py`` and ``paper/scripts/latent_probe.py`` read one run's
checkpoint. With ``out=<results>/<experiment>/macro_length_probes.json`` they add their result
to that file, a small committed file like the decoder ceiling's, and
``paper/scripts/report.py render`` turns it into two tables under the experiment. A run is
named by what it trained (task, seed, the SAC settings it changed, env steps), not by its
folder, which is local to the machine it ran on. Probing the same run again replaces its row.
Light to import: no torch.

Examples:
    >>> import json, tempfile
    >>> from pathlib import Path
    >>> from easrl.config import SACConfig, SACCriticConfig, SACPriorConfig, TrainConfig
    >>> cfg = TrainConfig(algo=SACConfig(critic=SACCriticConfig(q_init=-20.0)), seed=7)
    >>> run = probe_run_identity(cfg, env_steps=6000)
    >>> run["setting"], run["env_steps"]
    ('algo.q_init=-20.0', 6000)
    >>> no_prior = SACConfig(prior=SACPriorConfig(target_kl=10.0))
    >>> probe_run_identity(TrainConfig(algo=no_prior), 10)["setting"]
    'preset'

    >>> path = Path(tempfile.mkdtemp()) / PROBES_FILE
    >>> _ = add_probe_entry(path, "critic", run, {"q_by_length": {"1": -4.5}}, "cmd a")
    >>> _ = add_probe_entry(path, "critic", run, {"q_by_length": {"1": -4.4}}, "cmd b")
    >>> [(e["result"]["q_by_length"], e["commands"]) for e in json.loads(path.read_text())]
    [({'1': -4.4}, ['cmd a', 'cmd b'])]
"""

from __future__ import annotations

import json
import math
import os
import shlex
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from easrl.config import FLAT_SAC_KEYS, ActionSpaceConfig, SACConfig, TrainConfig

__all__ = [
    "PROBES_FILE",
    "PROBE_KINDS",
    "probe_run_identity",
    "probe_command",
    "add_probe_entry",
    "record_probe",
    "load_probe_entries",
    "format_probes",
]

PROBES_FILE = "macro_length_probes.json"
"""Per experiment folder: the probes' entries (one per probe and run)."""

PROBE_KINDS = ("critic", "latent", "failure")

SAC_SETTINGS = (
    "critic_input",
    "sub_macro_samples",
    "clip_targets",
    "q_init",
    "alpha_init",
    "prior",
    "target_kl",
    "demo_fraction",
    "bc_weight",
    "bc_target",
)
"""SAC options the diagnosis varied: a run's ``setting`` lists those it changed
(``target_kl`` only with a prior: without one it is unused), by the flat names the recorded
probes use (``algo.q_init``; in the config ``algo.critic.q_init``, :data:`FLAT_SAC_KEYS`)."""


def _setting(algo: Any, key: str) -> Any:
    """The value of the SAC setting ``key`` (a name of :data:`SAC_SETTINGS`) in ``algo``."""
    if key in FLAT_SAC_KEYS:
        group, name = FLAT_SAC_KEYS[key]
        return getattr(getattr(algo, group), name)
    return getattr(algo, key)


_RUN_KEYS = ("env", "seed", "setting", "env_steps")
_RUN_HEAD = ("task", "decoder", "seed", "setting", "env steps")


_NO_FLOOR = ActionSpaceConfig().min_macro_length
"""The library's default macro floor (none): a setting names the floor only when it differs."""

_SPELLED_OUT = {
    "algo.prior": str(SACConfig().prior.kind),
    "action_space.min_macro_length": str(_NO_FLOOR),
}
"""Latent-action keys a setting leaves out at their library default, and that default."""


def probe_run_identity(cfg: TrainConfig, env_steps: int) -> dict[str, Any]:
    """What names a probed run: its task, seed, changed SAC settings and env steps."""
    defaults = SACConfig()
    sac = cfg.algo.name == "sac"
    prior = cfg.algo.prior.kind
    changed = [
        f"algo.{key}={_setting(cfg.algo, key)}"
        for key in SAC_SETTINGS
        if sac
        and _setting(cfg.algo, key) != _setting(defaults, key)
        and not (key == "target_kl" and prior == "none")
    ]
    floor = int(cfg.action_space.min_macro_length)
    if floor != _NO_FLOOR:
        changed.append(f"action_space.min_macro_length={floor}")
    if cfg.her is False:
        changed.append("her=false")
    model = _get(getattr(cfg, "decoder", None), "model") or {}
    return {
        "env": cfg.env.name,
        "seed": int(cfg.seed),
        "setting": " ".join(changed) or "preset",
        "env_steps": int(env_steps),
        "action_space": cfg.action_space.name,
        "decoder_units": _get(model, "units"),
        "decoder_epochs": _get(model, "epochs"),
    }


def _get(node: Any, key: str) -> Any:
    """``node[key]`` or ``node.key`` (configs come back as dicts or dataclasses)."""
    value = node.get(key) if isinstance(node, Mapping) else getattr(node, key, None)
    return list(value) if isinstance(value, list | tuple) else value


def add_probe_entry(
    path: str | os.PathLike,
    probe: str,
    run: Mapping[str, Any],
    result: Mapping[str, Any],
    command: str,
) -> Path:
    """Add (or replace) one probe's ``result`` for ``run`` in a :data:`PROBES_FILE`,
    atomically; other entries keep their order, and every command is kept."""
    if probe not in PROBE_KINDS:
        raise ValueError(f"unknown probe {probe!r}; expected one of {PROBE_KINDS}")
    missing = [k for k in _RUN_KEYS if k not in run]
    if missing:
        raise ValueError(f"a probed run needs {list(_RUN_KEYS)}; {missing} missing")
    path = Path(path)
    entries = load_probe_entries(path)
    key = (probe, *(run[k] for k in _RUN_KEYS))
    keys = [(e["probe"], *(e["run"][k] for k in _RUN_KEYS)) for e in entries]
    old = entries[keys.index(key)] if key in keys else {}
    entry = {
        "probe": probe,
        "run": dict(run),
        "result": dict(result),
        "commands": [c for c in old.get("commands", []) if c != command] + [command],
    }
    if old:
        entries[keys.index(key)] = entry
    else:
        entries.append(entry)
    from easrl.checkpoint import atomic_write_text

    return atomic_write_text(path, json.dumps(entries, indent=2) + "\n")


def probe_command(probe: str, overrides: Sequence[str]) -> str:
    """The command line recorded for a probe script run with ``overrides``: the run folder,
    which is local to the machine, as ``<run>``, and without ``out=`` (the row's task, seed
    and setting name the run).

    Examples:
        >>> probe_command("critic", ["run=runs/x", "states=64", "out=p.json", "lengths=[1,3]"])
        "python paper/scripts/critic_probe.py <run> states=64 'lengths=[1,3]'"
    """
    args = [a for a in overrides if not a.startswith(("out=", "run="))]
    return " ".join(["python", f"paper/scripts/{probe}_probe.py", "<run>", *map(shlex.quote, args)])


def record_probe(
    path: str | os.PathLike,
    probe: str,
    cfg: TrainConfig,
    env_steps: int,
    result: Mapping[str, Any],
    overrides: Sequence[str],
) -> Path:
    """:func:`add_probe_entry` for a probe script run with ``overrides`` (the command is
    :func:`probe_command`'s)."""
    command = probe_command(probe, overrides)
    return add_probe_entry(path, probe, probe_run_identity(cfg, env_steps), result, command)


def load_probe_entries(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The entries of a :data:`PROBES_FILE` (``[]`` if there is none)."""
    path = Path(path)
    if not path.is_file():
        return []
    entries = json.loads(path.read_text())
    if not isinstance(entries, list) or not all(
        isinstance(e, dict) and {"probe", "run", "result"} <= set(e) for e in entries
    ):
        raise ValueError(
            f"{path} is not a probe record (a JSON list of probe entries); delete it and "
            "rerun paper/scripts/critic_probe.py / paper/scripts/latent_probe.py with out=PATH"
        )
    return entries


def _spelled_out(entries: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """``entries`` with each latent run's setting naming the keys of :data:`_SPELLED_OUT`
    that another latent row of the same table names: where one row reads
    ``algo.prior=learned``, a row without a prior says ``algo.prior=none`` rather than
    leaving the reader to infer it from an absence.

    Examples:
        >>> rows = [{"run": {"setting": s, "action_space": "latent"}}
        ...         for s in ("algo.prior=learned action_space.min_macro_length=3", "preset")]
        >>> for e in _spelled_out(rows):
        ...     print(e["run"]["setting"])
        algo.prior=learned action_space.min_macro_length=3
        algo.prior=none action_space.min_macro_length=1
    """

    def latent(e: Mapping[str, Any]) -> bool:
        return e["run"].get("action_space") != "primitive"

    named = {
        key
        for e in entries
        if latent(e)
        for word in e["run"]["setting"].split("; ")[0].split()
        for key in _SPELLED_OUT
        if word.startswith(key + "=")
    }
    out = []
    for e in entries:
        head, sep, tail = e["run"]["setting"].partition("; ")
        words = [] if head == "preset" else head.split()
        missing = [
            k for k in _SPELLED_OUT if k in named and not any(w.startswith(k + "=") for w in words)
        ]
        if latent(e) and missing:
            prior = [f"{k}={_SPELLED_OUT[k]}" for k in missing if k.startswith("algo.")]
            rest = [f"{k}={_SPELLED_OUT[k]}" for k in missing if not k.startswith("algo.")]
            setting = " ".join(prior + words + rest) + sep + tail
            e = {**e, "run": {**e["run"], "setting": setting}}
        out.append(e)
    return out


def _run_cells(run: Mapping[str, Any]) -> list[str]:
    units, epochs = run.get("decoder_units"), run.get("decoder_epochs")
    decoder = f"{units} x {epochs}" if units else "?"
    if run.get("action_space") == "primitive":
        decoder = "none (primitive actions)"
    return [
        str(run["env"]),
        decoder,
        str(run["seed"]),
        f"`{run['setting']}`",
        f"{run['env_steps']:,}",
    ]


def _critic_table(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    lengths = sorted({int(k) for e in entries for k in e["result"]["q_by_length"]})
    head = [*_RUN_HEAD, *[f"Q at k={k}" for k in lengths]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        q = e["result"]["q_by_length"]
        cells = [f"{q[str(k)]:+.2f}" if str(k) in q else "" for k in lengths]
        lines.append("| " + " | ".join(_run_cells(e["run"]) + cells) + " |")
    return lines


def _latent_table(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    head = [
        *_RUN_HEAD,
        "length units (length at low / 0 / high: policy's mean, share near the edge)",
        "all units near the edge (prior)",
        "decoded length: policy (share <= 2)",
        "prior",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        r = e["result"]
        units = "; ".join(
            f"{u['unit']}: {' / '.join(f'{m:.1f}' for m in u['length_at'].values())}: "
            f"{u['policy_mean']:+.2f}, {u['policy_at_edge']:.2f}"
            for u in r["units"][:2]
        )
        cells = [
            units,
            f"{r['policy_at_edge_all_units']:.2f} ({r['prior_at_edge_all_units']:.2f})",
            f"{r['policy_length_mean']:.1f} ({r['policy_length_le2']:.2f})",
            f"{r['prior_length_mean']:.1f}",
        ]
        lines.append("| " + " | ".join(_run_cells(e["run"]) + cells) + " |")
    return lines


def _num(value: float | None, digits: int) -> str:
    """``value`` to ``digits`` decimals; ``-`` where there is none (no such episodes)."""
    return "-" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def _failures_table(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    # the outcome classes in their recorded order (success first), without importing torch
    outcomes = list(entries[0]["result"]["shares"])
    head = [
        *_RUN_HEAD,
        "episodes",
        *[name.replace("_", " ") for name in outcomes],
        "success, goal in the air / on the table",
        "macro length: success / failures",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for e in entries:
        r = e["result"]
        per = r["per_outcome"]
        failed = [per[n] for n in outcomes[1:] if per[n]["episodes"]]
        n_failed = sum(p["episodes"] for p in failed)
        fail_len = (
            sum(p["macro_length"] * p["episodes"] for p in failed) / n_failed if n_failed else None
        )
        cells = [
            str(r["episodes"]),
            *[f"{r['shares'][n]:.3f}" for n in outcomes],
            f"{_num(r['success_goal_in_air'], 3)} / {_num(r['success_goal_on_table'], 3)}",
            f"{_num(per['success']['macro_length'], 1)} / {_num(fail_len, 1)}",
        ]
        lines.append("| " + " | ".join(_run_cells(e["run"]) + cells) + " |")
    return lines


def format_probes(entries: Sequence[Mapping[str, Any]]) -> str:
    """The recorded probes as Markdown: one table per probe kind, with the commands."""
    parts = []
    failures = _spelled_out([e for e in entries if e["probe"] == "failure"])
    critic = _spelled_out([e for e in entries if e["probe"] == "critic"])
    latent = _spelled_out([e for e in entries if e["probe"] == "latent"])
    if critic:
        parts += [
            "**Critic length profile** (`paper/scripts/critic_probe.py <run>`): the critics' min Q "
            "for a macro action with zero summed actions, at each executed length k, averaged "
            "over the run's latest replayed states. Under the sparse -1/0 reward Q lies in "
            "[-20, 0]; a profile that falls with k pulls the actor to short macro actions.",
            "",
            *_critic_table(critic),
            "",
        ]
    if latent:
        parts += [
            "**Latent usage** (`paper/scripts/latent_probe.py <run>`): the two latent units that "
            "move the decoded length most (mean length with the unit at the box's low end, 0 "
            "and high end, the other units from the prior N(0, 1)); where the deterministic "
            "policy puts them in the run's latest replayed states, and how often beyond 80% of "
            "the box's half-width; the decoded length of the policy's latents against latents "
            "from the prior.",
            "",
            *_latent_table(latent),
            "",
        ]
    if parts:
        commands = sorted({c for e in critic + latent for c in e.get("commands", [])})
        parts.append(
            "Produced by " + "; ".join(f"`{c}`" for c in commands) + ", on the checkpoint of "
            "`python scripts/train.py experiment=paper_fetch env=<task> action_space=latent "
            "seed=<seed> total_env_steps=<env steps> <setting>` (or of a longer run's "
            "checkpoint at that step), on the run's own decoder."
        )
    if failures:
        commands = sorted({c for e in failures for c in e.get("commands", [])})
        parts += [
            "",
            "**How the episodes fail** (`paper/scripts/failure_probe.py <run>`, on the run's "
            "final checkpoint, the policy's mode): each evaluation episode sorted, first match "
            "wins, into success (the object ends within 5 cm of the goal), left the goal "
            "(within 5 cm at some step, outside at the end), untouched (the object never moved "
            "1 cm), lifted elsewhere (lifted 2 cm or more, never near the goal) and pushed not "
            "lifted (moved, never lifted, never near the goal).",
            "",
            *_failures_table(failures),
            "",
            "Produced by " + "; ".join(f"`{c}`" for c in commands) + ".",
        ]
    return "\n".join(parts).strip()
