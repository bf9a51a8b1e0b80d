"""Exceptions raised by easrl.

Every error says what is wrong and how to fix it. They subclass the built-in exception a
user would catch anyway (``ValueError``, ``KeyError``, ``RuntimeError``), so existing
``except ValueError`` code keeps working.

Examples:
    >>> from easrl.errors import DatasetError
    >>> try:
    ...     raise DatasetError("demos.npz: episode 3 is empty; drop it or re-record it")
    ... except ValueError as err:
    ...     print(type(err).__name__)
    DatasetError
"""

from __future__ import annotations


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
        >>> from easrl.config import SACConfig, TrainConfig, validate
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
