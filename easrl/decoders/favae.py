"""FAVAE: a ladder VAE with 1-D convolutions over time, and its decoder for the transform.

The network (:class:`FAVAE`: one strided 1-D conv block and one ladder of latents per level,
decoded top-down) and its loss (:func:`favae_loss`: ``recon + beta * sum_l |KL_l - C_l|``,
``KL_l`` in nats per sequence) are described in :mod:`easrl.decoders.favae_model` and
re-exported here. This module holds the settings (:class:`FAVAEConfig`), the decoder the
transform runs (:class:`FAVAEDecoder`), the training loop (:func:`train_favae`) and the
reconstruction scores (:func:`evaluate_decoder`).

``capacity="auto"`` is the supplement's recipe: train with ``probe_beta`` (0.1) and ``C = 0``,
read each ladder's final KL, use them as ``C``, retrain with the target ``beta``.

Epochs: the paper trains 10000 epochs; the default here is ``epochs=1000`` with a cosine
learning-rate decay, plus ``probe_epochs=300`` for ``capacity="auto"``; raise ``epochs`` for the
paper's schedule. What that costs on a CPU and where the loss flattens on our demos:
docs/pipeline.md ("Fitting the FAVAE on a CPU").

Examples:
    >>> import torch
    >>> from easrl.demos.macro import build_macro_dataset
    >>> from easrl.decoders.favae import FAVAEConfig, train_favae
    >>> eps = [torch.cat([torch.ones(5, 2), -torch.ones(7, 2)]) for _ in range(4)]
    >>> ds = build_macro_dataset(eps, [[5]] * 4)
    >>> dec, report = train_favae(ds, FAVAEConfig(units=[2, 1], epochs=2), progress=False)
    >>> actions, length = dec.decode(torch.zeros(3, dec.latent_dim))
    >>> actions.shape, length.shape
    (torch.Size([3, 7, 2]), torch.Size([3]))
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import Tensor, nn

from easrl.decoders.base import ActionSequenceDecoder, lengths_from_on_off, register_decoder
from easrl.decoders.favae_model import FAVAE, favae_loss
from easrl.demos.macro import MacroActionDataset
from easrl.errors import DatasetError, LatentActionError, SpecMismatchError

__all__ = [
    "FAVAEConfig",
    "FAVAE",
    "FAVAEDecoder",
    "favae_loss",
    "train_favae",
    "evaluate_decoder",
    "default_units",
]


HORIZON_TOLERANCE = 1e-6
"""A macro's decode stops at a horizon when it has stopped before it and its soft probability
of still running there is below this (:meth:`FAVAEDecoder.decode_with_mask`)."""

OFF_LOGIT = 30.0
"""The on/off logits (``-OFF_LOGIT``, ``+OFF_LOGIT``) of steps past a decode horizon."""


def default_units(action_dim: int) -> list[int]:
    """The paper's latent units per ladder: ``[4, 2, 1]`` for 2-D actions (ContinuousWorld),
    ``[12, 8, 4]`` for larger action spaces (RobotHand / Fetch).

    Examples:
        >>> default_units(2), default_units(4)
        ([4, 2, 1], [12, 8, 4])
    """
    return [4, 2, 1] if action_dim <= 2 else [12, 8, 4]


@dataclass
class FAVAEConfig:
    """Model and training settings of :func:`train_favae`.

    Args:
        units: latent units per ladder, lowest ladder first (``None``: :func:`default_units`).
        channels: conv channels.
        kernel_size: conv kernel size (odd).
        hidden: width of the decoder's top-down MLP.
        lr, batch_size: Adam learning rate and mini-batch size (paper: 1e-3, 128).
        epochs: passes over the training segments (paper: 10000; see the module docstring).
        lr_schedule: ``"cosine"`` (anneal the lr to 0 over training: a short schedule ends
            converged, without the late spikes constant-lr Adam shows) or ``"constant"``
            (the paper's).
        grad_clip: max gradient norm (``None``: off).
        beta: weight of the capacity term ``|KL_l - C_l|``.
        capacity: ``C`` per ladder: a list, ``None`` (all 0: a beta-VAE), or ``"auto"``.
        probe_beta, probe_epochs: the ``"auto"`` probe run (``probe_epochs=None``: ``epochs``;
            300 by default, see docs/pipeline.md; never more than ``epochs``).
        seed: torch seed of init and batch order.
        log_every: epochs between ``log_fn`` calls.

    Examples:
        >>> FAVAEConfig(units=[4, 2, 1], capacity=[12.0, 5.5, 3.1]).beta
        0.1
    """

    units: list[int] | None = None
    channels: int = 32
    kernel_size: int = 5
    hidden: int = 128
    lr: float = 1e-3
    batch_size: int = 128
    epochs: int = 1000
    lr_schedule: str = "cosine"
    grad_clip: float | None = 10.0
    beta: float = 0.1
    capacity: list[float] | str | None = None
    probe_beta: float = 0.1
    probe_epochs: int | None = 300
    seed: int = 0
    log_every: int = 10

    def __post_init__(self) -> None:
        if self.units is not None:
            self.units = [int(u) for u in self.units]
            if not self.units or min(self.units) < 1:
                raise ValueError(
                    f"FAVAEConfig.units must be a non-empty list of ints >= 1, got {self.units}"
                )
        if isinstance(self.capacity, str) and self.capacity != "auto":
            raise ValueError(
                f"FAVAEConfig.capacity must be a list, None or 'auto', got {self.capacity!r}"
            )
        if self.capacity is not None and not isinstance(self.capacity, str):
            self.capacity = [float(c) for c in self.capacity]
            if self.units is not None and len(self.capacity) != len(self.units):
                raise ValueError(
                    f"FAVAEConfig.capacity has {len(self.capacity)} entries but there are "
                    f"{len(self.units)} ladders (units={self.units}); give one C per ladder"
                )
        if self.kernel_size % 2 == 0 or self.kernel_size < 1:
            raise ValueError(f"FAVAEConfig.kernel_size must be odd, got {self.kernel_size}")
        if self.lr_schedule not in ("cosine", "constant"):
            raise ValueError(
                f"FAVAEConfig.lr_schedule must be 'cosine' or 'constant', got {self.lr_schedule!r}"
            )
        if self.epochs < 1 or self.batch_size < 1 or self.lr <= 0:
            raise ValueError("FAVAEConfig.epochs and batch_size must be >= 1 and lr > 0")

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> FAVAEConfig:
        """Build from a plain mapping (e.g. a Hydra config section); unknown keys are an error."""
        d = dict(d or {})
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(
                f"unknown FAVAE settings {sorted(unknown)}; "
                f"known: {sorted(cls.__dataclass_fields__)}"
            )
        if d.get("units") is not None:
            d["units"] = list(d["units"])
        if d.get("capacity") is not None and not isinstance(d["capacity"], str):
            d["capacity"] = list(d["capacity"])
        return cls(**d)


@register_decoder
class FAVAEDecoder(ActionSequenceDecoder):
    """The trained FAVAE as an :class:`~easrl.decoders.base.ActionSequenceDecoder` (``"favae"``).

    ``decode(z)`` runs only the decoder branch, with the decoder mean (deterministic):
    normalised actions are mapped back to env units (``x * std + mean``) and clipped to the
    bounds; the length is the first step where ``action_off`` beats ``action_on``
    (:func:`~easrl.decoders.base.lengths_from_on_off`, at least 1). Latents are clamped to
    ``±z_clip`` first so that absurd inputs still give finite outputs; NaN/inf raise.

    Args:
        action_dim, max_length, units, channels, kernel_size, hidden: the :class:`FAVAE`.
        mean, std: per-channel action normalisation (env units = ``x * std + mean``).
        action_low, action_high: the env's action bounds.
        z_clip: latent clamp.

    Examples:
        >>> import torch
        >>> dec = FAVAEDecoder(action_dim=2, max_length=6, units=[2, 1])
        >>> actions, length = dec.decode(torch.full((4, 3), 1e3))
        >>> bool(actions.abs().max() <= 1.0), bool(((length >= 1) & (length <= 6)).all())
        (True, True)
    """

    kind = "favae"

    def __init__(
        self,
        action_dim: int,
        max_length: int,
        units: Sequence[int] = (4, 2, 1),
        channels: int = 32,
        kernel_size: int = 5,
        hidden: int = 128,
        mean: float | Sequence[float] = 0.0,
        std: float | Sequence[float] = 1.0,
        action_low: float | Sequence[float] = -1.0,
        action_high: float | Sequence[float] = 1.0,
        z_clip: float = 50.0,
    ) -> None:
        units = [int(u) for u in units]
        super().__init__(sum(units), action_dim, max_length, action_low, action_high)
        self.model = FAVAE(action_dim, max_length, units, channels, kernel_size, hidden)
        self._arch = {
            "units": units,
            "channels": int(channels),
            "kernel_size": int(kernel_size),
            "hidden": int(hidden),
        }
        mean_t = torch.as_tensor(mean, dtype=torch.float32).flatten().expand(action_dim).clone()
        std_t = torch.as_tensor(std, dtype=torch.float32).flatten().expand(action_dim).clone()
        self.register_buffer("action_mean", mean_t)
        self.register_buffer("action_std", std_t)
        self.z_clip = float(z_clip)

    @property
    def units(self) -> list[int]:
        return list(self._arch["units"])

    def config(self) -> dict[str, Any]:
        return {
            "action_dim": self.action_dim,
            "max_length": self.max_length,
            **self._arch,
            "mean": self.action_mean.tolist(),
            "std": self.action_std.tolist(),
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
            "z_clip": self.z_clip,
        }

    def decode_raw(self, z: Tensor, horizon: int | None = None) -> Tensor:
        """``z [*B, D]`` -> the model's raw output ``[*B, L, A+2]`` (normalised, logits).

        With ``horizon``, see :meth:`decode_with_mask`."""
        self.check_latent(z)
        if not bool(torch.isfinite(z).all()):
            raise LatentActionError(
                f"{type(self).__name__}.decode got NaN or inf latents (shape {tuple(z.shape)}); "
                "check the policy's outputs"
            )
        batch = z.shape[:-1]
        if not z.requires_grad and torch.is_grad_enabled():
            with torch.no_grad():  # RL-time decoding: no autograd graph
                return self.decode_raw(z, horizon)
        z = (
            z.reshape(-1, self.latent_dim)
            .to(self.action_mean.dtype)
            .clamp(-self.z_clip, self.z_clip)
        )
        if horizon is None or int(horizon) >= self.max_length:
            out = self.model.decode(z)
        else:
            out = self._decode_within(z, int(horizon))
        return out.reshape(*batch, self.max_length, self.action_dim + 2)

    def _decode_within(self, z: Tensor, horizon: int) -> Tensor:
        """The raw output of ``z [N, D]``, decoded ``horizon`` steps deep where that suffices.

        Every latent is decoded for ``horizon`` steps. Where its macro stops within them and
        its soft probability of still running at the last of them is below
        :data:`HORIZON_TOLERANCE`, the steps past ``horizon`` are filled with "off" (logits
        ``-/+ OFF_LOGIT``, normalised action 0); the other latents are decoded whole.
        """
        if horizon < 1:
            raise ValueError(f"a decode horizon must be >= 1 step, got {horizon}")
        A = self.action_dim
        head = self.model.decode(z, steps=horizon)
        on, off = head[..., A], head[..., A + 1]
        p_run = torch.sigmoid(on[:, 1:] - off[:, 1:])  # step 0 always runs
        still = p_run.log().sum(-1) >= math.log(HORIZON_TOLERANCE)
        whole = still | (lengths_from_on_off(on, off) >= horizon)
        tail = head.new_zeros(z.shape[0], self.max_length - horizon, A + 2)
        tail[..., A], tail[..., A + 1] = -OFF_LOGIT, OFF_LOGIT
        out = torch.cat([head, tail], dim=1)
        if bool(whole.any()):
            rows = whole.nonzero().squeeze(1)
            out = out.index_put((rows,), self.model.decode(z[rows]))
        return out

    def lengths_of(self, out: Tensor) -> Tensor:
        """Lengths from a raw output's on/off logit channels."""
        A = self.action_dim
        return lengths_from_on_off(out[..., A], out[..., A + 1])

    def decode(self, z: Tensor) -> tuple[Tensor, Tensor]:
        out = self.decode_raw(z)
        A = self.action_dim
        actions = self.clip_actions(out[..., :A] * self.action_std + self.action_mean)
        return actions, self.lengths_of(out)

    def decode_with_mask(self, z: Tensor, horizon: int | None = None) -> tuple[Tensor, Tensor]:
        """The executed-step mask, with a straight-through gradient from the on/off logits.

        Forward it is the hard mask of :meth:`decode`'s length; backward it is the soft
        probability of still running, ``prod_{m <= j} sigmoid(on_m - off_m)`` (step 0
        always runs), so gradients reach the macro's length as well as its actions. With a
        :attr:`min_length` floor the first ``min_length`` steps always run.

        ``horizon`` (``None``: ``L_max``) decodes only that many steps of every latent whose
        macro stops before them with a soft probability of still running there below
        :data:`HORIZON_TOLERANCE`, and the whole sequence of the others: the actions,
        lengths and hard mask are those of the whole decode, and the backward pass leaves
        out only the soft mask's tail past ``horizon`` (below that probability). A critic
        scoring short macros pays for their steps only (``algo.critic.decode_horizon``).

        Examples:
            >>> import torch
            >>> dec = FAVAEDecoder(action_dim=2, max_length=40, units=[2, 1])
            >>> z = torch.randn(16, 3)
            >>> actions, mask = dec.decode_with_mask(z)
            >>> cut_actions, cut_mask = dec.decode_with_mask(z, horizon=12)
            >>> bool(torch.equal(mask, cut_mask))
            True
            >>> torch.allclose(actions * mask[..., None], cut_actions * cut_mask[..., None],
            ...                atol=1e-5)
            True
        """
        out = self.decode_raw(z, horizon)
        A = self.action_dim
        actions = self.clip_actions(out[..., :A] * self.action_std + self.action_mean)
        lengths = self.floor_lengths(self.lengths_of(out))
        steps = torch.arange(self.max_length, device=out.device)
        hard = (steps < lengths.unsqueeze(-1)).to(actions.dtype)
        p_run = torch.sigmoid(out[..., A] - out[..., A + 1]).to(actions.dtype)
        floor = self.min_length
        p_run = torch.cat([torch.ones_like(p_run[..., :floor]), p_run[..., floor:]], dim=-1)
        soft = torch.cumprod(p_run, dim=-1)
        return actions, hard + (soft - soft.detach())

    def encode(self, sequences: Tensor) -> Tensor:
        """Posterior means ``[N, latent_dim]`` of macro-action sequences ``[N, L, A+2]``."""
        if sequences.shape[-2:] != (self.max_length, self.action_dim + 2):
            raise SpecMismatchError(
                f"{type(self).__name__} encodes sequences [N, {self.max_length}, "
                f"{self.action_dim + 2}], got {tuple(sequences.shape)}"
            )
        mus, _ = self.model.encode(sequences.to(self.action_mean.dtype))
        return torch.cat(mus, dim=-1)

    @classmethod
    def for_dataset(
        cls, dataset: MacroActionDataset, cfg: FAVAEConfig, units: Sequence[int]
    ) -> FAVAEDecoder:
        """A fresh (untrained) decoder sized for ``dataset``."""
        return cls(
            dataset.action_dim,
            dataset.max_length,
            units,
            cfg.channels,
            cfg.kernel_size,
            cfg.hidden,
            dataset.mean.tolist(),
            dataset.std.tolist(),
            dataset.action_low.tolist(),
            dataset.action_high.tolist(),
        )


def _check_dataset(dataset: MacroActionDataset) -> None:
    if not isinstance(dataset, MacroActionDataset):
        raise DatasetError(
            f"expected a MacroActionDataset, got {type(dataset).__name__}; "
            "build one with build_macro_dataset"
        )
    if len(dataset) == 0:
        raise DatasetError("the macro-action dataset is empty; segment some demos first")
    if not bool(torch.isfinite(dataset.sequences).all()):
        raise DatasetError(
            "the macro-action dataset holds NaN or inf values; rebuild it from clean demos"
        )


def _fit(
    decoder: FAVAEDecoder,
    data: Tensor,
    cfg: FAVAEConfig,
    beta: float,
    capacity: Sequence[float] | None,
    epochs: int,
    progress: bool,
    log_fn: Callable[[dict[str, float]], None] | None,
    desc: str,
    step_offset: int = 0,
) -> list[dict[str, float]]:
    model = decoder.model
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    gen = torch.Generator().manual_seed(int(cfg.seed))
    n = data.shape[0]
    bs = min(int(cfg.batch_size), n)
    n_batches = math.ceil(n / bs)
    sched = None
    if cfg.lr_schedule == "cosine":
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(epochs * n_batches, 1))
    history: list[dict[str, float]] = []
    it = range(epochs)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc=desc, leave=False)
    for epoch in it:
        perm = torch.randperm(n, generator=gen)
        sums: dict[str, float] = {}
        for b in range(n_batches):
            xb = data[perm[b * bs : (b + 1) * bs]]
            loss, stats = favae_loss(model, xb, beta, capacity)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.grad_clip:
                nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            if sched is not None:
                sched.step()
            for k, v in stats.items():
                sums[k] = sums.get(k, 0.0) + v * xb.shape[0]
        stats = {k: v / n for k, v in sums.items()}
        if (epoch + 1) % max(cfg.log_every, 1) == 0 or epoch == epochs - 1:
            row = {"epoch": float(epoch + 1 + step_offset), **stats}
            history.append(row)
            if log_fn is not None:
                log_fn(row)
        if progress:
            it.set_postfix(
                loss=f"{stats['loss']:.2f}",
                kl="/".join(f"{stats[f'kl_{i}']:.1f}" for i in range(len(model.units))),
            )
    model.eval()
    return history


@torch.no_grad()
def evaluate_decoder(
    decoder: ActionSequenceDecoder, dataset: MacroActionDataset
) -> dict[str, float]:
    """Reconstruction quality of a trained decoder on macro actions (e.g. held-out ones).

    Encodes each sequence (posterior mean), decodes it, and reports ``mse`` (env units, on
    the true segment's steps), ``length_acc`` (share with ``|decoded - true| <= 1``),
    ``length_exact``, ``length_mae`` and, for VAE decoders, ``kl_<l>`` per ladder. The
    :class:`~easrl.decoders.baselines.SegmentLibraryDecoder` has no encoder: it is scored with
    its best-matching stored segment (an oracle choice).

    Examples:
        >>> import torch
        >>> from easrl.demos.macro import build_macro_dataset
        >>> ds = build_macro_dataset([torch.zeros(8, 2)], [[4]])
        >>> sorted(evaluate_decoder(FAVAEDecoder(2, ds.max_length, [2, 1]), ds))[:2]
        ['kl_0', 'kl_1']
    """
    _check_dataset(dataset)
    if decoder.action_dim != dataset.action_dim:
        raise SpecMismatchError(
            f"decoder action size {decoder.action_dim} != dataset action size {dataset.action_dim}"
        )
    A, L = dataset.action_dim, min(decoder.max_length, dataset.max_length)
    target = dataset.env_actions()[:, :L]
    true_len = dataset.lengths.clamp(max=decoder.max_length)
    result: dict[str, float] = {}
    if hasattr(decoder, "encode"):
        seq = dataset.sequences
        if seq.shape[1] != decoder.max_length:
            pad = decoder.max_length - seq.shape[1]
            if pad < 0:
                raise SpecMismatchError(
                    f"dataset L_max {seq.shape[1]} > decoder max_length {decoder.max_length}"
                )
            fill = torch.zeros(seq.shape[0], pad, A + 2)
            fill[..., A + 1] = 1.0
            seq = torch.cat([seq, fill], 1)
        if isinstance(decoder, FAVAEDecoder):
            mus, logvars = decoder.model.encode(seq)
            for l, (mu, lv) in enumerate(zip(mus, logvars)):  # noqa: E741
                result[f"kl_{l}"] = float((0.5 * (mu.pow(2) + lv.exp() - 1.0 - lv).sum(-1)).mean())
        actions, length = decoder.decode(decoder.encode(seq))
        actions = actions[:, :L]
    else:
        actions, length = decoder.best_match(target, true_len)
        actions = actions[:, :L]
    mask = (torch.arange(L)[None, :] < true_len[:, None]).float().unsqueeze(-1)
    mse = float(((actions - target).pow(2) * mask).sum() / (mask.sum() * A))
    diff = (length - true_len).abs()
    result.update(
        {
            "mse": mse,
            "length_acc": float((diff <= 1).float().mean()),
            "length_exact": float((diff == 0).float().mean()),
            "length_mae": float(diff.float().mean()),
            "n": float(len(dataset)),
        }
    )
    return result


def train_favae(
    dataset: MacroActionDataset,
    cfg: FAVAEConfig | None = None,
    progress: bool = True,
    log_fn: Callable[[dict[str, float]], None] | None = None,
    val_dataset: MacroActionDataset | None = None,
    decoder_cls: type[FAVAEDecoder] = FAVAEDecoder,
) -> tuple[FAVAEDecoder, dict[str, Any]]:
    """Train a FAVAE on a macro-action dataset; return the decoder and a report.

    Args:
        dataset: training segments.
        cfg: settings (default :class:`FAVAEConfig`).
        progress: tqdm bar over epochs.
        log_fn: called with a dict of floats (epoch, loss, recon, mse, kl_<l>...) every
            ``cfg.log_every`` epochs (e.g. a CSV logger).
        val_dataset: held-out segments, scored with :func:`evaluate_decoder` at the end.
        decoder_cls: the decoder class to build (baselines pass their own subclass).

    Returns:
        ``(decoder, report)``: the trained decoder (eval mode) and a plain-typed dict with
        ``config``, ``units``, ``capacity`` (C used), ``probe_kl`` (``"auto"`` only),
        ``final`` (last training stats), ``train`` / ``val`` (:func:`evaluate_decoder`),
        ``train_seconds`` and ``history``.
    """
    cfg = cfg or FAVAEConfig()
    _check_dataset(dataset)
    units = cfg.units or default_units(dataset.action_dim)
    capacity = cfg.capacity
    if isinstance(capacity, list) and len(capacity) != len(units):
        raise ValueError(f"capacity has {len(capacity)} entries for {len(units)} ladders ({units})")
    data = dataset.sequences.float()
    start = time.perf_counter()
    history: list[dict[str, float]] = []
    probe_kl = None
    if capacity == "auto":
        probe_epochs = min(cfg.probe_epochs or cfg.epochs, cfg.epochs)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            probe = decoder_cls.for_dataset(dataset, cfg, units)
            hist = _fit(
                probe,
                data,
                cfg,
                cfg.probe_beta,
                None,
                probe_epochs,
                progress,
                None,
                "FAVAE probe (C=auto)",
            )
        history += [{**h, "phase": 0.0} for h in hist]
        probe_kl = [
            float(v) for k, v in evaluate_decoder(probe, dataset).items() if k.startswith("kl_")
        ]
        capacity = probe_kl
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        decoder = decoder_cls.for_dataset(dataset, cfg, units)
        hist = _fit(
            decoder,
            data,
            cfg,
            cfg.beta,
            capacity,
            cfg.epochs,
            progress,
            log_fn,
            f"fit {decoder_cls.kind}",
        )
    history += [{**h, "phase": 1.0} for h in hist]
    seconds = time.perf_counter() - start
    report: dict[str, Any] = {
        "kind": decoder_cls.kind,
        "config": asdict(cfg),
        "units": list(units),
        "capacity": list(capacity) if capacity is not None else None,
        "probe_kl": probe_kl,
        "final": {k: v for k, v in hist[-1].items() if k != "epoch"},
        "train": evaluate_decoder(decoder, dataset),
        "val": evaluate_decoder(decoder, val_dataset)
        if val_dataset is not None and len(val_dataset)
        else None,
        "train_seconds": seconds,
        "n_train": len(dataset),
        "n_val": len(val_dataset) if val_dataset is not None else 0,
        "history": history,
    }
    return decoder, report
