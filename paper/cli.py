"""The paper scripts' command line: Hydra, with a config per script under ``paper/conf/``.

Every option is a ``key=value`` override of the script's config (``--help`` lists them).
Leading bare words name the script's main subjects by position, so that
``report.py collect paper_smdp multirun/x`` means
``report.py action=collect experiment=paper_smdp runs=[multirun/x]``. Input that cannot work
(an unknown key, an override Hydra cannot read) stops with one line naming it and the fix,
before Hydra starts; a task stops on bad values with :class:`UsageError`, one line too.

Examples:
    >>> positional = ("action", "experiment", "runs...")
    >>> to_overrides(["collect", "paper_smdp", "a", "b", "note=x"], positional)
    ["action='collect'", "experiment='paper_smdp'", "runs=['a','b']", 'note=x']
    >>> try:
    ...     check_overrides("report", ["experimnet=paper_smdp"])
    ... except UsageError as err:
    ...     print(err)  # doctest: +ELLIPSIS
    unknown option 'experimnet'; the options are action, experiment, runs, ... (see --help)
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

__all__ = [
    "CONF_DIR",
    "UsageError",
    "to_overrides",
    "check_overrides",
    "run_script",
    "task_overrides",
]

CONF_DIR = Path(__file__).resolve().parent / "conf"
"""The scripts' configs: ``<script name>.yaml`` each."""

HYDRA_FLAGS_WITH_VALUES = {
    "--cfg",
    "-c",
    "--package",
    "-p",
    "--config-path",
    "-cp",
    "--config-name",
    "-cn",
    "--config-dir",
    "-cd",
    "--experimental-rerun",
}
"""Hydra's own flags that take the next argument as their value."""

INFO_TOPICS = {"all", "config", "defaults", "defaults-tree", "plugins", "searchpath"}
"""The optional values of Hydra's ``--info``."""


class UsageError(ValueError):
    """Bad command-line input: the message is one line naming what is wrong and the fix.

    Examples:
        >>> str(UsageError("runs is empty; name the sweep folders"))
        'runs is empty; name the sweep folders'
    """


def _quoted(value: str) -> str:
    """``value`` as a quoted string of Hydra's override grammar."""
    if "'" not in value:
        return f"'{value}'"
    return '"' + value.replace('"', '\\"') + '"'


def to_overrides(words: Sequence[str], positional: Sequence[str]) -> list[str]:
    """``words`` (no flags) as Hydra overrides: bare words (no ``=``) become ``key=value``
    by position, ``positional`` naming the keys in order (a last key ending in ``...``
    takes the remaining bare words as a list); ``key=value`` words stay as they are."""
    keys = list(positional)
    many = bool(keys) and keys[-1].endswith("...")
    bare = [w for w in words if "=" not in w]
    named = [w for w in words if "=" in w]
    out: list[str] = []
    for i, word in enumerate(bare):
        if i < len(keys) - many:
            out.append(f"{keys[i]}={_quoted(word)}")
        elif many:
            rest = bare[len(keys) - 1 :]
            out.append(f"{keys[-1][:-3]}=[" + ",".join(_quoted(w) for w in rest) + "]")
            break
        else:
            names = " and ".join(k.removesuffix("...") for k in keys) or "no bare words"
            raise UsageError(
                f"{word!r} is neither key=value nor one of the script's bare words "
                f"({names}); write it as key=value (see --help)"
            )
    return out + named


def _known_keys(config_name: str) -> list[str]:
    config = OmegaConf.to_container(OmegaConf.load(CONF_DIR / f"{config_name}.yaml"))
    return [k for k in config if k not in ("defaults", "hydra")]


def check_overrides(config_name: str, overrides: Sequence[str], multirun: bool = False) -> None:
    """Raise :class:`UsageError` for an override Hydra cannot read or apply: bad grammar,
    an unknown key, or a comma list outside a multirun."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    known = _known_keys(config_name)
    parser = OverridesParser.create()
    for text in overrides:
        try:
            override = parser.parse_override(text)
        except HydraException as err:
            reason = str(err).splitlines()[0] if str(err) else "not key=value"
            raise UsageError(
                f"cannot read {text!r} ({reason}); write key=value and quote a value that holds "
                "commas, brackets or ';' inside the argument, e.g. \"note='2 cores; shared'\""
            ) from None
        key = override.key_or_group.split(".")[0]
        if key != "hydra" and key not in known and not override.is_add():
            raise UsageError(
                f"unknown option {key!r}; the options are {', '.join(known)} (see --help)"
            )
        if override.is_sweep_override() and not multirun:
            raise UsageError(
                f"{text!r} is several values: write a list, {override.key_or_group}=[a,b], "
                f"or quote a text that holds commas, \"{override.key_or_group}='a, b'\""
            )


def _split_flags(args: Sequence[str]) -> tuple[list[str], list[str]]:
    """Hydra's flags (with their values) and the other arguments, each in order."""
    flags, words = [], []
    it = iter(range(len(args)))
    for i in it:
        arg = args[i]
        if not arg.startswith("-"):
            words.append(arg)
            continue
        flags.append(arg)
        takes_value = arg in HYDRA_FLAGS_WITH_VALUES
        takes_topic = arg in ("--info", "-i") and i + 1 < len(args) and args[i + 1] in INFO_TOPICS
        if (takes_value or takes_topic) and i + 1 < len(args):
            flags.append(args[next(it)])
    return flags, words


def run_script(
    task: Callable[[DictConfig], None],
    config_name: str,
    positional: Sequence[str] = (),
    argv: Sequence[str] | None = None,
) -> int:
    """Run ``task`` on the config ``paper/conf/<config_name>.yaml`` with the overrides in
    ``argv`` (default ``sys.argv[1:]``; see :func:`to_overrides`), through Hydra. Bad input,
    here or as :class:`UsageError` from ``task``, exits with ``error: <one line>``."""
    import hydra

    args = list(sys.argv[1:] if argv is None else argv)
    flags, words = _split_flags(args)
    try:
        overrides = to_overrides(words, positional)
        asks_help = {"--help", "-h", "--hydra-help"} & set(flags)
        if not asks_help:
            check_overrides(config_name, overrides, multirun={"-m", "--multirun"} & set(flags))
    except UsageError as err:
        raise SystemExit(f"error: {err}") from None

    def guarded(cfg: DictConfig) -> None:
        try:
            task(cfg)
        except UsageError as err:
            raise SystemExit(f"error: {err}") from None

    guarded.__module__ = task.__module__
    main = hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name=config_name)
    saved = sys.argv
    sys.argv = [saved[0] if saved else config_name, *flags, *overrides]
    try:
        main(guarded)()
    finally:
        sys.argv = saved
    return 0


def task_overrides() -> list[str]:
    """The overrides the running script was given (bare words as their ``key=value``), for
    the command a script records with its results. Call it inside a task."""
    from hydra.core.hydra_config import HydraConfig

    return list(HydraConfig.get().overrides.task)
