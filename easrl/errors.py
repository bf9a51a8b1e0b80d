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
    """Base class of every error easrl raises on purpose."""


class DatasetError(EasrlError, ValueError):
    """A demonstration or macro-action file is missing, malformed or unusable."""


class CheckpointError(EasrlError, RuntimeError):
    """A checkpoint file cannot be read, is corrupt, or is of the wrong kind."""


class SpecMismatchError(EasrlError, ValueError):
    """A decoder and an environment disagree (action size, bounds, device...)."""


class LatentActionError(EasrlError, ValueError):
    """A policy produced an unusable latent action (NaN, inf, wrong shape, out of bounds)."""


class UnknownEnvError(EasrlError, KeyError):
    """An environment name is not one easrl knows."""

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return str(self.args[0]) if self.args else ""
