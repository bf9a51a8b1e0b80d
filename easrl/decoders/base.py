"""The decoder interface that :class:`~easrl.transform.LatentActionTransform` needs.

A decoder maps a batch of latent actions ``z`` to macro actions::

    actions, length = decoder.decode(z)
    # z:       [*B, latent_dim]            float
    # actions: [*B, max_length, action_dim] float, env units, clipped to the action bounds
    # length:  [*B]                         int64, in [1, max_length]

Every decoder is an ``nn.Module`` (so ``state_dict`` carries it) and is saved to a single
checkpoint file holding its kind, its constructor config, its weights and the action spec
it was trained for (see :func:`save_decoder` / :func:`load_decoder`).

This module also holds the simple decoders the baselines need: :class:`RawChunkDecoder`
(fixed-length chunks of raw actions), :class:`ActionRepeatDecoder` (FiGAR-like action
repetition) and :class:`ConstantChunkDecoder` (one fixed chunk, for tests and benchmarks).
Learned decoders (FAVAE and its comparison models) live in :mod:`easrl.decoders.favae` and
:mod:`easrl.decoders.baselines` and register themselves with :func:`register_decoder`.

Examples:
    >>> import torch
    >>> from easrl.decoders import RawChunkDecoder
    >>> dec = RawChunkDecoder(action_dim=2, chunk_length=3, action_low=-1.0, action_high=1.0)
    >>> actions, length = dec.decode(torch.zeros(5, dec.latent_dim))
    >>> actions.shape, length.tolist()
    (torch.Size([5, 3, 2]), [3, 3, 3, 3, 3])
"""

from __future__ import annotations

import importlib
import inspect
import math
import os
import warnings
from collections.abc import Mapping
from typing import Any, ClassVar

import torch
from torch import Tensor, nn

from easrl.action_bounds import as_bound
from easrl.checkpoint import atomic_save, safe_load
from easrl.errors import CheckpointError, SpecMismatchError

DECODER_FORMAT = "easrl.decoder/1"

_DECODER_REGISTRY: dict[str, type[ActionSequenceDecoder]] = {}
# Modules that register learned decoders; imported lazily by load_decoder.
_DECODER_MODULES = ("easrl.decoders.simple", "easrl.decoders.favae", "easrl.decoders.baselines")

DECODER_SIZE_LIMITS: dict[str, int] = {
    "action_dim": 1024,
    "latent_dim": 4096,
    "max_length": 10_000,
    "chunk_length": 10_000,
    "max_repeat": 10_000,
    "length": 10_000,
    "units": 4096,
    "channels": 4096,
    "hidden": 16_384,
    "kernel_size": 255,
}
"""Largest value :func:`load_decoder` accepts for each size entry of a checkpoint's
``config`` (for ``units``: each ladder's). Sizes must also be ints >= 1."""

MAX_LADDERS = 64
"""Most entries :func:`load_decoder` accepts in a config's ``units`` list."""

MAX_DECODER_PARAMETERS = 50_000_000
"""Most weights (parameters and buffers, 200 MB in float32) a decoder file's config may
build; checked on PyTorch's meta device before anything is allocated. easrl's decoders
have well under a million."""


def register_decoder(cls: type[ActionSequenceDecoder]) -> type[ActionSequenceDecoder]:
    """Class decorator: make ``cls`` loadable by :func:`load_decoder` under ``cls.kind``."""
    if not getattr(cls, "kind", None):
        raise TypeError(f"{cls.__name__} must set a class attribute 'kind' to be registered")
    _DECODER_REGISTRY[cls.kind] = cls
    return cls


class ActionSequenceDecoder(nn.Module):
    """Base class: a module that decodes latent actions into variable-length action chunks.

    Subclasses implement :meth:`decode` and :meth:`config` (the keyword arguments that
    rebuild them), set a unique class attribute ``kind`` and are decorated with
    :func:`register_decoder`.

    Args:
        latent_dim: size of ``z``.
        action_dim: size of one primitive action.
        max_length: the longest chunk the decoder can return (``L_max``).
        action_low, action_high: the env's action bounds (scalars or one per channel);
            decoded actions are clipped to them.

    Attributes:
        min_length: the shortest macro action that is executed (default 1: as decoded).
            An execution setting, not part of the weights or :meth:`config`: the
            :class:`~easrl.transform.LatentActionTransform` runs at least this many of the
            decoded steps, and :meth:`decode_with_mask` reports the same floored mask, so a
            critic that reads the macro sees what the env executes.

    Examples:
        >>> import torch
        >>> from easrl.decoders import ConstantChunkDecoder
        >>> dec = ConstantChunkDecoder(torch.ones(4, 2) * 0.5, length=2)
        >>> actions, length = dec(torch.zeros(3, 1))
        >>> actions.shape, length.tolist()
        (torch.Size([3, 4, 2]), [2, 2, 2])
        >>> dec.min_length = 3
        >>> dec.decode_with_mask(torch.zeros(1, 1))[1].tolist()
        [[1.0, 1.0, 1.0, 0.0]]
    """

    kind: ClassVar[str] = ""

    def __init__(
        self,
        latent_dim: int,
        action_dim: int,
        max_length: int,
        action_low: float | Tensor | list[float] = -1.0,
        action_high: float | Tensor | list[float] = 1.0,
    ) -> None:
        super().__init__()
        if latent_dim < 1 or action_dim < 1 or max_length < 1:
            raise ValueError(
                f"latent_dim, action_dim and max_length must be >= 1, got "
                f"{latent_dim}, {action_dim}, {max_length}"
            )
        self.latent_dim = int(latent_dim)
        self.action_dim = int(action_dim)
        self.max_length = int(max_length)
        self._min_length = 1
        low = as_bound(action_low, action_dim, "action_low")
        high = as_bound(action_high, action_dim, "action_high")
        if low.device.type != "meta" and not bool((low <= high).all()):
            raise ValueError(f"action_low {low.tolist()} must be <= action_high {high.tolist()}")
        self.register_buffer("action_low", low)
        self.register_buffer("action_high", high)

    @property
    def min_length(self) -> int:
        """The shortest executed macro action (``1 <= min_length <= max_length``)."""
        return self._min_length

    @min_length.setter
    def min_length(self, value: int) -> None:
        if isinstance(value, bool) or int(value) != value or not 1 <= value <= self.max_length:
            raise ValueError(
                f"{type(self).__name__}.min_length must be a whole number in [1, "
                f"{self.max_length}] (its longest macro action), got {value!r}"
            )
        self._min_length = int(value)

    def floor_lengths(self, lengths: Tensor) -> Tensor:
        """``lengths`` raised to :attr:`min_length` (and capped at ``max_length``)."""
        return lengths.clamp(self._min_length, self.max_length)

    # -- the interface -------------------------------------------------------------------
    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        """Decode ``z [*B, latent_dim]`` into ``(actions [*B, L, A], length [*B])``."""
        raise NotImplementedError

    def forward(self, z: Tensor) -> tuple[Tensor, Tensor]:
        return self.decode(z)

    def decode_with_mask(self, z: Tensor, horizon: int | None = None) -> tuple[Tensor, Tensor]:
        """``(actions [*B, L, A], running [*B, L])``: ``running`` is 1.0 on executed steps.

        For gradient-based users (a critic that scores ``z`` by its macro action): decoders
        whose length comes from differentiable scores override this so that ``running``
        carries a gradient (straight-through); the default mask is constant. Lengths are
        floored at :attr:`min_length`, as the transform executes them. ``horizon`` lets a
        decoder compute fewer steps where the macro has stopped before them (FAVAE); the
        others ignore it.
        """
        actions, lengths = self.decode(z)
        steps = torch.arange(actions.shape[-2], device=actions.device)
        return actions, (steps < self.floor_lengths(lengths).unsqueeze(-1)).to(actions.dtype)

    def config(self) -> dict[str, Any]:
        """Plain-typed keyword arguments that rebuild this decoder (weights excluded)."""
        raise NotImplementedError

    # -- helpers for subclasses ------------------------------------------------------------
    def clip_actions(self, actions: Tensor) -> Tensor:
        """Clip ``actions [..., A]`` to the action bounds."""
        return torch.maximum(torch.minimum(actions, self.action_high), self.action_low)

    def check_latent(self, z: Tensor) -> None:
        """Raise a clear error when ``z`` does not end with ``latent_dim``."""
        if z.shape[-1] != self.latent_dim:
            raise SpecMismatchError(
                f"{type(self).__name__} expects latents of size {self.latent_dim} in the last "
                f"dimension, got shape {tuple(z.shape)}"
            )

    def action_spec_dict(self) -> dict[str, Any]:
        return {
            "shape": [self.action_dim],
            "low": self.action_low.tolist(),
            "high": self.action_high.tolist(),
        }


def lengths_from_on_off(action_on: Tensor, action_off: Tensor) -> Tensor:
    """Read macro-action lengths from decoded ``action_on`` / ``action_off`` channels.

    Args:
        action_on, action_off: ``[*B, L]`` scores (probabilities or logits, the same scale
            for both). A step is "off" where ``action_off > action_on``.

    Returns:
        ``[*B]`` int64: the index of the first "off" step (``L`` if none), at least 1.

    Examples:
        >>> import torch
        >>> on = torch.tensor([[1., 1., 0., 0.], [0., 0., 0., 0.]])
        >>> lengths_from_on_off(on, 1 - on).tolist()
        [2, 1]
    """
    off = action_off > action_on
    L = off.shape[-1]
    idx = torch.arange(L, device=off.device).expand_as(off)
    first_off = torch.where(off, idx, torch.full_like(idx, L)).amin(dim=-1)
    return first_off.clamp(min=1)


def save_decoder(
    decoder: ActionSequenceDecoder, path: str | os.PathLike, meta: dict[str, Any] | None = None
) -> None:
    """Write ``decoder`` to one checkpoint file (atomically).

    The file holds ``format``, ``kind``, ``config``, ``state_dict`` (CPU tensors),
    ``action_spec`` (shape, low, high) and ``meta`` (plain types: training config,
    dataset, losses...). It loads with ``torch.load(..., weights_only=True)``.

    Examples:
        >>> import tempfile
        >>> from easrl.decoders import RawChunkDecoder, load_decoder
        >>> path = tempfile.mkdtemp() + "/decoder.pt"
        >>> save_decoder(RawChunkDecoder(action_dim=2, chunk_length=3), path, meta={"note": "toy"})
        >>> again = load_decoder(path)
        >>> again.kind, again.max_length, again.checkpoint_meta["note"]
        ('raw_chunk', 3, 'toy')
    """
    if not decoder.kind or decoder.kind not in _DECODER_REGISTRY:
        raise TypeError(
            f"{type(decoder).__name__} is not a registered decoder; use @register_decoder"
        )
    state = {k: v.detach().cpu() for k, v in decoder.state_dict().items()}
    atomic_save(
        {
            "format": DECODER_FORMAT,
            "kind": decoder.kind,
            "config": decoder.config(),
            "state_dict": state,
            "action_spec": decoder.action_spec_dict(),
            "meta": dict(meta or {}),
        },
        path,
    )


def _plain(value: Any) -> bool:
    """Whether ``value`` is a plain config value (numbers, strings, lists and dicts)."""
    if value is None or isinstance(value, bool | int | float | str):
        return True
    if isinstance(value, list | tuple):
        return all(_plain(v) for v in value)
    if isinstance(value, Mapping):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return False


def _check_decoder_config(cls: type[ActionSequenceDecoder], config: Any, where: str) -> None:
    """The stored constructor config: a dict of known, plain, bounded arguments."""
    if not isinstance(config, Mapping) or not all(isinstance(k, str) for k in config):
        raise CheckpointError(
            f"{where}: 'config' must be a dict of keyword arguments, got "
            f"{type(config).__name__}; rebuild the checkpoint"
        )
    params = inspect.signature(cls.__init__).parameters
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    unknown = sorted(set(config) - set(params) - {"self"})
    if unknown and not takes_any:
        raise CheckpointError(
            f"{where}: 'config' has arguments {unknown} that {cls.__name__} does not take; the "
            "file is corrupt or was written by another version, rebuild it"
        )
    for key, value in config.items():
        if not _plain(value):
            raise CheckpointError(
                f"{where}: config entry {key!r} is a {type(value).__name__}; a decoder config "
                "holds only numbers, strings, lists and dicts, rebuild the checkpoint"
            )
        limit = DECODER_SIZE_LIMITS.get(key)
        if limit is None or value is None:
            continue
        sizes = list(value) if key == "units" and isinstance(value, list | tuple) else [value]
        if key == "units" and not 1 <= len(sizes) <= MAX_LADDERS:
            raise CheckpointError(
                f"{where}: config 'units' has {len(sizes)} ladders, expected 1..{MAX_LADDERS}; "
                "the file is corrupt, rebuild it"
            )
        for size in sizes:
            if isinstance(size, bool) or not isinstance(size, int) or not 1 <= size <= limit:
                raise CheckpointError(
                    f"{where}: config {key!r}={value!r} is not a size in 1..{limit}; the file "
                    "is corrupt or not an easrl decoder, rebuild it"
                )


def _check_weights_fit(
    cls: type[ActionSequenceDecoder], config: Mapping[str, Any], state: Any, where: str
) -> None:
    """Build the decoder on PyTorch's meta device (no memory, no RNG) and compare its
    weight shapes with the file's, so a config that does not match its weights is refused
    before the real decoder is allocated; then count the weights that config builds
    (at most :data:`MAX_DECODER_PARAMETERS`). Decoders whose construction needs real values
    skip the shape check, and their count is the file's own."""
    if not isinstance(state, Mapping) or not all(isinstance(v, Tensor) for v in state.values()):
        raise CheckpointError(
            f"{where}: 'state_dict' must map names to tensors; the file is corrupt, rebuild it"
        )
    stored = {k: tuple(v.shape) for k, v in state.items()}
    try:
        with torch.device("meta"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            probe = cls(**config)
        expected = {k: tuple(v.shape) for k, v in probe.state_dict().items()}
    except Exception:  # noqa: BLE001 - construction needs real data: no dry check
        expected = stored
    if expected != stored:
        diff = sorted(
            f"{k}: file {stored.get(k)} vs config {expected.get(k)}"
            for k in set(expected) | set(stored)
            if expected.get(k) != stored.get(k)
        )
        raise CheckpointError(
            f"{where}: its weights do not fit its config ({'; '.join(diff[:3])}"
            f"{'; ...' if len(diff) > 3 else ''}); the file is corrupt or was edited, rebuild it"
        )
    count = sum(math.prod(shape) for shape in expected.values())
    if count > MAX_DECODER_PARAMETERS:
        raise CheckpointError(
            f"{where}: its config builds a {cls.__name__} of {count:,} weights, more than "
            f"the {MAX_DECODER_PARAMETERS:,} a decoder may have (easrl.decoders.base."
            "MAX_DECODER_PARAMETERS); the file is corrupt or crafted, rebuild it"
        )


def load_decoder(
    path: str | os.PathLike,
    map_location: str | torch.device = "cpu",
    expected_action_dim: int | None = None,
) -> ActionSequenceDecoder:
    """Load a decoder written by :func:`save_decoder`.

    The file is untrusted input: it is read with ``weights_only=True`` and its content
    hash verified (:func:`easrl.checkpoint.safe_load`); its ``kind`` must be a registered
    decoder, its ``config`` may hold only that class's keyword arguments as plain values,
    with sizes within :data:`DECODER_SIZE_LIMITS`, and its weights must have the shapes
    that config builds, checked before the decoder is allocated.

    Raises:
        CheckpointError: missing, corrupt or non-decoder file, unknown kind, a config
            that is not plain or out of bounds, weights that do not fit the stored config.
        SpecMismatchError: ``expected_action_dim`` given and different from the file's.

    Examples:
        >>> import tempfile
        >>> from easrl.decoders import RawChunkDecoder
        >>> path = tempfile.mkdtemp() + "/decoder.pt"
        >>> save_decoder(RawChunkDecoder(action_dim=2, chunk_length=3), path)
        >>> load_decoder(path).max_length
        3
    """
    ckpt = safe_load(path, map_location="cpu", expected_format="easrl.decoder")
    where = f"decoder checkpoint {str(path)!r}"
    for key in ("kind", "config", "state_dict", "action_spec"):
        if key not in ckpt:
            raise CheckpointError(f"{where} lacks the entry {key!r}; rebuild it")
    kind = ckpt["kind"]
    if not isinstance(kind, str):
        raise CheckpointError(
            f"{where} has a kind of type {type(kind).__name__}, expected a name such as "
            "'favae'; the file is corrupt, rebuild it"
        )
    if kind not in _DECODER_REGISTRY:
        for module in _DECODER_MODULES:
            try:
                importlib.import_module(module)
            except ImportError:
                pass
    if kind not in _DECODER_REGISTRY:
        raise CheckpointError(
            f"{where} is of unknown kind {kind!r}; known kinds: {sorted(_DECODER_REGISTRY)}"
        )
    try:
        file_dim = int(ckpt["action_spec"]["shape"][-1])
    except (KeyError, IndexError, TypeError, ValueError) as err:
        raise CheckpointError(
            f"{where} has an unreadable action_spec {ckpt['action_spec']!r}; rebuild it"
        ) from err
    if expected_action_dim is not None and file_dim != expected_action_dim:
        raise SpecMismatchError(
            f"{where} decodes actions of size {file_dim}, but the "
            f"environment's actions have size {expected_action_dim}; fit a decoder on demos "
            "with the same action space (scripts/fit_decoder.py) or pick the matching env"
        )
    cls = _DECODER_REGISTRY[kind]
    config = dict(ckpt["config"]) if isinstance(ckpt["config"], Mapping) else ckpt["config"]
    _check_decoder_config(cls, config, where)
    _check_weights_fit(cls, config, ckpt["state_dict"], where)
    try:
        decoder = cls(**config)
    except (TypeError, ValueError) as err:
        raise CheckpointError(
            f"{where}: its config does not build a {cls.__name__} "
            f"({str(err).splitlines()[0] if str(err) else type(err).__name__}); rebuild it"
        ) from err
    try:
        decoder.load_state_dict(ckpt["state_dict"])
    except RuntimeError as err:
        raise CheckpointError(
            f"{where}: weights do not fit its config ({err}); the file "
            "is corrupt or was edited, rebuild it"
        ) from err
    decoder.checkpoint_meta = ckpt.get("meta", {})
    return decoder.to(map_location).eval()
