"""Exceptions raised by easrl.

Every error says what is wrong and how to fix it. They subclass the built-in exception a
user would catch anyway (``ValueError``, ``KeyError``, ``RuntimeError``), so existing
``except ValueError`` code keeps working. :func:`one_line_errors` and :func:`run_script`
make the scripts end such an error with one line on stderr.

Examples:
    >>> from easrl.errors import DatasetError
    >>> try:
    ...     raise DatasetError("demos.npz: episode 3 is empty; drop it or re-record it")
    ... except ValueError as err:
    ...     print(type(err).__name__)
    DatasetError
"""

from __future__ import annotations

import contextlib
import errno
import sys
import traceback
from collections.abc import Callable, Iterator
from typing import Any


class EasrlError(Exception):
    """Base class of every error easrl raises on purpose.

    Examples:
        >>> from easrl.errors import CheckpointError, EasrlError
        >>> issubclass(CheckpointError, EasrlError)
        True
    """


class ConfigError(EasrlError, ValueError):
    """A setting is out of range, of the wrong type, or contradicts another one.

    Examples:
        >>> from easrl.config import SACConfig, TrainConfig
        >>> from easrl.config_validation import validate
        >>> from easrl.errors import ConfigError
        >>> try:
        ...     validate(TrainConfig(algo=SACConfig(), eval_every=-1))
        ... except ConfigError as err:
        ...     print(err)
        eval_every=-1 must be >= 0 (0: only at the end)
    """


class DatasetError(EasrlError, ValueError):
    """A demonstration or macro-action file is missing, malformed or unusable.

    Examples:
        >>> from easrl.errors import DatasetError
        >>> isinstance(DatasetError("demos.npz holds no episodes"), ValueError)
        True
    """


class CheckpointError(EasrlError, RuntimeError):
    """A checkpoint file cannot be read, is corrupt, or is of the wrong kind.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from easrl.checkpoint import safe_load
        >>> from easrl.errors import CheckpointError
        >>> bad = Path(tempfile.mkdtemp()) / "checkpoint.pt"
        >>> _ = bad.write_bytes(b"not a checkpoint")
        >>> try:
        ...     safe_load(bad)
        ... except CheckpointError as err:
        ...     print(type(err).__name__, isinstance(err, RuntimeError))
        CheckpointError True
    """


class NotWritableError(EasrlError, PermissionError):
    """An output or artifacts folder cannot be created or written.

    Examples:
        >>> from easrl.errors import NotWritableError
        >>> isinstance(NotWritableError("runs/ is read-only; choose another folder"), OSError)
        True
    """


class SpecMismatchError(EasrlError, ValueError):
    """A decoder and an environment disagree (action size, bounds, device...).

    Examples:
        >>> from easrl.errors import SpecMismatchError
        >>> isinstance(SpecMismatchError("decoder actions have size 4, the env's size 1"),
        ...     ValueError)
        True
    """


class LatentActionError(EasrlError, ValueError):
    """A policy produced an unusable latent action (NaN, inf, wrong shape, out of bounds).

    Examples:
        >>> import torch
        >>> from easrl.errors import LatentActionError
        >>> from easrl.decoders.favae import FAVAEDecoder
        >>> decoder = FAVAEDecoder(action_dim=2, max_length=6, units=[2, 1])
        >>> try:
        ...     decoder.decode(torch.full((1, 3), float("nan")))
        ... except LatentActionError as err:
        ...     print(type(err).__name__)
        LatentActionError
    """


class UnknownEnvError(EasrlError, KeyError):
    """An environment name is not one easrl knows.

    Examples:
        >>> from easrl.envs import make_env
        >>> from easrl.errors import UnknownEnvError
        >>> try:
        ...     make_env("FetchReech")
        ... except UnknownEnvError as err:
        ...     print(isinstance(err, KeyError), "FetchReach" in str(err))
        True True
    """

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


# ----------------------------------------------------------------------------- scripts
class ReportedExit(SystemExit):
    """The exit of a script that has already printed its one-line error.

    Examples:
        >>> from easrl.errors import ReportedExit
        >>> ReportedExit(1).code
        1
    """


class RunStopped(ReportedExit):
    """A run stopped by SIGINT or SIGTERM after writing a checkpoint (and saying so).

    Its exit status is the shell's for the signal: 130 for SIGINT, 143 for SIGTERM.

    Examples:
        >>> import signal
        >>> stop = RunStopped(signal.SIGTERM, "stopped by SIGTERM at env step 64")
        >>> stop.code, stop.signal_name
        (143, 'SIGTERM')
    """

    def __init__(self, signum: int, message: str) -> None:
        import signal

        super().__init__(128 + int(signum))
        self.signal_name = signal.Signals(signum).name
        self.message = message

    def __str__(self) -> str:
        return self.message


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def _config_leaves(cfg: Any) -> dict[str, str]:
    """``{"a.b": value}`` for each string leaf of a (DictConfig or plain) config, unresolved."""
    try:
        from omegaconf import OmegaConf

        tree = OmegaConf.to_container(cfg, resolve=False) if OmegaConf.is_config(cfg) else cfg
    except Exception:  # noqa: BLE001 - no omegaconf, or a config it cannot read
        tree = cfg
    out: dict[str, str] = {}

    def walk(node: Any, prefix: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{prefix}.{k}" if prefix else str(k))
        elif isinstance(node, str) and node:
            out[prefix] = node

    walk(tree, "")
    return out


def _short(text: str, keep: int = 48) -> str:
    return text if len(text) <= keep else f"{text[:keep]}... ({len(text)} characters)"


def _interpolating_key(err: BaseException, cfg: Any) -> str | None:
    """The key whose ``${...}`` value names what ``err`` says is missing (OmegaConf errors
    raised from the root carry no ``full_key``)."""
    import re

    if cfg is None:
        return None
    names = re.findall(r"'([^']+)'", _first_line(err))
    for key, value in _config_leaves(cfg).items():
        if "${" in value and any(n in value for n in names):
            return key
    return None


def _path_key(path: str, cfg: Any) -> tuple[str | None, str | None]:
    """The config key whose value made ``path``'s over-long name: the value holds that
    name, or the name holds the value's own last part (a file named after the demos)."""
    long = [c for c in path.split("/") if len(c.encode()) > 255] or [path]
    best: tuple[int, str, str] | None = None
    for key, value in _config_leaves(cfg).items():
        tail = value.rstrip("/").rsplit("/", 1)[-1]
        if any(c in value for c in long):
            score = 2 * len(value)
        elif tail and any(tail in c for c in long):
            score = len(tail)
        else:
            continue
        if best is None or score > best[0]:
            best = (score, key, value)
    return (best[1], best[2]) if best else (None, None)


def input_error_line(err: BaseException, cfg: Any = None) -> str | None:
    """One line for the input errors that are not easrl's own (``None``: a bug, not one).

    * an OmegaConf error (a missing ``???`` value, a broken ``${...}`` interpolation) names
      its key and the fix;
    * a path too long for the file system (``ENAMETOOLONG``) names the config key whose
      value it came from when ``cfg`` is given.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> cfg = OmegaConf.create({"demos": "???", "seed": "${nope}", "out": "/tmp/" + "a" * 300})
        >>> try:
        ...     cfg.demos
        ... except Exception as err:
        ...     print(input_error_line(err))
        demos is required (its value is ???): pass demos=VALUE on the command line
        >>> try:
        ...     cfg.seed
        ... except Exception as err:
        ...     print(input_error_line(err, cfg))  # doctest: +ELLIPSIS
        seed='${nope}': Interpolation key 'nope' not found; ...
        >>> import errno
        >>> long = OSError(errno.ENAMETOOLONG, "File name too long", cfg.out + "/x.pt")
        >>> input_error_line(long, cfg)  # doctest: +ELLIPSIS
        "out='/tmp/aaa...': a path name is longer than the file system allows ... shorter out"
    """
    module = type(err).__module__ or ""
    if module.startswith("omegaconf"):
        key = getattr(err, "full_key", None) or _interpolating_key(err, cfg) or "a config value"
        name = type(err).__name__
        if name == "MissingMandatoryValue":
            return f"{key} is required (its value is ???): pass {key}=VALUE on the command line"
        value = _config_leaves(cfg).get(key) if cfg is not None else None
        where = f"{key}={value!r}" if value is not None else str(key)
        if "Interpolation" in name or "Grammar" in name:
            return (
                f"{where}: {_first_line(err)}; a ${{...}} must name an existing key (e.g. "
                "${seed}) or a registered resolver, or pass a plain value"
            )
        return f"{where}: {_first_line(err)}"
    if isinstance(err, OSError) and err.errno == errno.ENAMETOOLONG:
        path = str(err.filename or "")
        key, value = _path_key(path, cfg) if cfg is not None else (None, None)
        if key is not None:
            return (
                f"{key}={_short(value)!r}: a path name is longer than the file system allows "
                f"({err.strerror}; at most 255 bytes a name); choose a shorter {key}"
            )
        return (
            f"{_short(path)!r}: a path name is longer than the file system allows "
            f"({err.strerror}; at most 255 bytes a name); choose a shorter path"
        )
    return None


@contextlib.contextmanager
def one_line_errors(cfg: Any = None) -> Iterator[None]:
    """Inside a script's Hydra task: any error ends the script with one line on stderr.

    An :class:`EasrlError` (a bad input, a refused file) prints only ``error: <message>``,
    and so do the input errors :func:`input_error_line` knows (a missing or broken config
    value, a path too long: pass the task's ``cfg`` to name the key it came from); any
    other exception (a bug) prints its traceback first. Either way the last line is the
    error and the exit status is 1, before Hydra would add its own lines.

    Examples:
        >>> import contextlib, io
        >>> err = io.StringIO()
        >>> with contextlib.redirect_stderr(err):
        ...     try:
        ...         with one_line_errors():
        ...             raise DatasetError("demos.npz holds no episodes; record some")
        ...     except SystemExit as exit_:
        ...         print(exit_.code)
        1
        >>> err.getvalue()
        'error: demos.npz holds no episodes; record some\\n'
    """
    try:
        yield
    except EasrlError as err:
        line = f"error: {_first_line(err)}"
    except Exception as err:  # noqa: BLE001 - a bug: keep its traceback, then one line
        known = input_error_line(err, cfg)
        if known is not None:
            line = f"error: {known}"
        else:
            traceback.print_exc()
            line = f"error: {type(err).__name__}: {_first_line(err)} (the traceback is above)"
    else:
        return
    sys.stderr.flush()
    print(line, file=sys.stderr, flush=True)
    raise ReportedExit(1)


class _StderrTail:
    """``sys.stderr`` that also keeps the last few KB written (to read Hydra's errors)."""

    def __init__(self, stream: Any, keep: int = 16_384) -> None:
        self.stream, self.keep, self.text = stream, keep, ""

    def write(self, text: str) -> int:
        self.text = (self.text + text)[-self.keep :]
        return self.stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


_HYDRA_HINT = "Set the environment variable HYDRA_FULL_ERROR=1"


def hydra_error_line(text: str) -> str | None:
    r"""Hydra's error message (what it printed before its HYDRA_FULL_ERROR hint) as one line.

    The message's unindented lines are joined with ``"; "``; a list of available options
    (an unknown group option) is kept, its search path dropped.

    Examples:
        >>> hydra_error_line("Could not override 'algo.lrr'.\nKey 'lrr' not in 'SACConfig'\n"
        ...                  "    full_key: algo.lrr\n\nSet the environment variable "
        ...                  "HYDRA_FULL_ERROR=1 for a complete stack trace.\n")
        "Could not override 'algo.lrr'; Key 'lrr' not in 'SACConfig'"
        >>> hydra_error_line("In 'c': Could not find 'env/Nope'\n\nAvailable options in "
        ...                  "'env':\n\tA\n\tB\nConfig search path:\n\tx\n\nSet the "
        ...                  "environment variable HYDRA_FULL_ERROR=1 for a complete stack trace.")
        "In 'c': Could not find 'env/Nope'; Available options in 'env': A, B"
    """
    if _HYDRA_HINT not in text:
        return None
    message = text[: text.rindex(_HYDRA_HINT)].rstrip()
    if "Traceback (most recent call last)" in message:  # keep what follows the last one
        message = message[message.rindex("Traceback (most recent call last)") :]
        message = "\n".join(ln for ln in message.splitlines()[1:] if not ln.startswith(" "))
    parts: list[str] = []
    options: list[str] | None = None
    for line in message.splitlines():
        if not line.strip():
            continue
        if line.startswith(("\t", " ")):
            if options is not None:
                options.append(line.strip())
            continue
        if options:
            parts[-1] += " " + ", ".join(options)
        options = [] if line.startswith("Available options") else None
        if line.startswith("Config search path"):
            break
        parts.append(line.strip().rstrip("."))
    if options:
        parts[-1] += " " + ", ".join(options)
    hint = moved_key_hint(message)
    return "; ".join(parts + ([hint] if hint else [])) or None


def moved_key_hint(message: str) -> str | None:
    """``"algo.X is now algo.<group>.<key>"`` when ``message`` names an algorithm key of the
    layout before the ``algo`` groups (:data:`easrl.config.FLAT_SAC_KEYS`), else ``None``.

    Examples:
        >>> moved_key_hint("Could not override 'algo.demo_fraction'")
        'algo.demo_fraction is now algo.demos.fraction'
        >>> moved_key_hint("Could not override 'algo.lrr'") is None
        True
    """
    import re

    from easrl.config import FLAT_PPO_KEYS, FLAT_SAC_KEYS

    moves = {**FLAT_SAC_KEYS, **FLAT_PPO_KEYS}
    for match in re.finditer(r"\balgo\.(\w+)\b(?!\.)", message):
        if match.group(1) in moves:
            group, key = moves[match.group(1)]
            return f"algo.{match.group(1)} is now algo.{group}.{key}"
    return None


def group_options(group: str) -> str:
    """The options of a Hydra config group, comma-separated (the ``easrl_options``
    resolver the scripts' ``--help`` templates use, e.g. ``${easrl_options:hydra/launcher}``).

    Only inside a Hydra app (it reads the running app's config search path).
    """
    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    return ", ".join(sorted(loader.get_group_options(group)))


def prepare_help(argv: list[str]) -> None:
    """Make a script's ``--help`` print resolved values (``artifacts``, not
    ``${oc.env:EASRL_ARTIFACTS,artifacts}``) and give its template the ``easrl_options``
    resolver (:func:`group_options`). ``argv`` is changed in place.

    Examples:
        >>> argv = ["train.py", "--help"]
        >>> prepare_help(argv)
        >>> argv
        ['train.py', '--help', '--resolve']
        >>> argv = ["train.py", "env=FetchReach"]
        >>> prepare_help(argv)
        >>> argv
        ['train.py', 'env=FetchReach']
    """
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("easrl_options"):
        OmegaConf.register_new_resolver("easrl_options", group_options)
    if any(a in ("--help", "-h") for a in argv[1:]) and "--resolve" not in argv:
        argv.append("--resolve")


def run_script(main: Callable[[], Any], script: str) -> Any:
    """Run a Hydra script's ``main`` so that its last stderr line is a one-line error.

    Errors inside the task are handled by :func:`one_line_errors`; for Hydra's own errors
    (an unknown key, a value of the wrong type) Hydra's message is repeated as the last
    line, after its ``HYDRA_FULL_ERROR`` hint, with where to find the options. ``--help``
    prints resolved values (:func:`prepare_help`). SIGINT and SIGTERM outside a training
    loop (which stops at its next checkpoint itself) end the script with one line and exit
    status 130 / 143 (:class:`RunStopped`).
    """
    import signal
    import threading

    prepare_help(sys.argv)

    def _stopped(signum: int, name: str) -> RunStopped:
        print(
            f"error: stopped by {name}; rerun the same command (a training run continues "
            "from its last checkpoint)",
            file=tail.stream,
            flush=True,
        )
        return RunStopped(signum, f"stopped by {name}")

    def _on_sigterm(signum: int, frame: Any) -> None:
        raise _stopped(signum, "SIGTERM")

    tail = _StderrTail(sys.stderr)
    sys.stderr = tail
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)  # training installs its own
    try:
        return main()
    except KeyboardInterrupt:
        raise _stopped(signal.SIGINT, "SIGINT") from None
    except ReportedExit:
        raise
    except SystemExit as exit_:
        if exit_.code not in (0, None):
            line = hydra_error_line(tail.text)
            if line:
                hint = (
                    "a folder cannot be created or written: point hydra.run.dir (and the "
                    "script's output options) to a writable place"
                    if "[Errno" in line
                    else f"python {script} --help lists the options"
                )
                print(f"error: {line} ({hint})", file=tail.stream, flush=True)
        raise
    finally:
        sys.stderr = tail.stream
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
