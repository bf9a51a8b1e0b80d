"""The FAVAE network, a ladder VAE with 1-D convolutions over time, and its training loss.

Model (:class:`FAVAE`), for a macro-action sequence ``x [B, L_max, A + 2]``
(see :mod:`easrl.demos.macro`):

* **encoder**: one strided 1-D conv block per ladder (``L -> ceil(L/2) -> ...``); ladder ``l``
  reads the output of block ``l`` (deeper = more abstract, longer-range) and maps it to
  ``mu_l, logvar_l`` of its ``units[l]`` latents;
* **decoder**: top-down: ``h = MLP_top(z_top)``, then ``h = MLP_l(z_l, h)`` for each lower
  ladder, then a linear map to ``[channels, L_max]`` and two 1-D convs to ``A + 2`` channels
  (normalised action means, ``action_on`` and ``action_off`` logits).

Loss (:func:`favae_loss`): ``recon + beta * sum_l |KL_l - C_l|`` where ``recon`` is the
Gaussian negative log-likelihood with unit variance (``0.5 * squared error``) of the action
channels on the steps where the macro action runs (padding carries no information), plus the
Bernoulli (BCE) loss of the on/off channels on every step; both summed over time and channels,
averaged over the batch (so ``KL_l`` is in nats per sequence, comparable to the paper's ``C``).

The settings, the decoder the transform runs and the training loop are in
:mod:`easrl.decoders.favae`.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

__all__ = ["FAVAE", "favae_loss"]


class FAVAE(nn.Module):
    """The ladder VAE (encoder + decoder) over ``[B, L_max, A + 2]`` macro-action sequences.

    Examples:
        >>> import torch
        >>> m = FAVAE(action_dim=2, max_length=10, units=[4, 2, 1])
        >>> out, mus, logvars = m(torch.zeros(3, 10, 4))
        >>> out.shape, [mu.shape[-1] for mu in mus]
        (torch.Size([3, 10, 4]), [4, 2, 1])
    """

    def __init__(
        self,
        action_dim: int,
        max_length: int,
        units: Sequence[int] = (4, 2, 1),
        channels: int = 32,
        kernel_size: int = 5,
        hidden: int = 128,
    ) -> None:
        super().__init__()
        self.action_dim, self.max_length = int(action_dim), int(max_length)
        self.units = [int(u) for u in units]
        c_in, pad = action_dim + 2, kernel_size // 2
        blocks, heads, length = [], [], max_length
        for l in range(len(self.units)):  # noqa: E741
            blocks.append(
                nn.Sequential(
                    nn.Conv1d(c_in if l == 0 else channels, channels, kernel_size, 2, pad), nn.ELU()
                )
            )
            length = (length - 1) // 2 + 1
            heads.append(nn.Linear(channels * length, 2 * self.units[l]))
        self.blocks, self.heads = nn.ModuleList(blocks), nn.ModuleList(heads)
        self.top_down = nn.ModuleList(
            nn.Linear(u + (hidden if l < len(self.units) - 1 else 0), hidden)
            for l, u in enumerate(self.units)  # noqa: E741
        )
        self.channels = channels
        self.to_seq = nn.Linear(hidden, channels * max_length)
        self.out = nn.Sequential(
            nn.ELU(),
            nn.Conv1d(channels, channels, kernel_size, 1, pad),
            nn.ELU(),
            nn.Conv1d(channels, c_in, 1),
        )

    @property
    def latent_dim(self) -> int:
        return sum(self.units)

    def encode(self, x: Tensor) -> tuple[list[Tensor], list[Tensor]]:
        """``x [B, L, A+2]`` -> per ladder ``mu_l``, ``logvar_l`` ``[B, units[l]]``."""
        h = x.transpose(1, 2)
        mus, logvars = [], []
        for block, head in zip(self.blocks, self.heads):
            h = block(h)
            mu, logvar = head(h.flatten(1)).chunk(2, dim=-1)
            mus.append(mu)
            logvars.append(logvar.clamp(-12.0, 8.0))
        return mus, logvars

    def decode(self, z: Tensor, steps: int | None = None) -> Tensor:
        """``z [B, sum(units)]`` -> ``[B, L, A+2]`` (normalised action means, on/off logits).

        With ``steps`` (< ``L_max``) only the first ``steps`` outputs are computed, as
        ``[B, steps, A+2]``: the same values as the first ``steps`` of the whole sequence
        (the convolution reads ``kernel_size // 2`` columns past each output, so that many
        more columns of the linear map are computed and dropped after it).

        Examples:
            >>> import torch
            >>> m = FAVAE(action_dim=2, max_length=20, units=[2, 1])
            >>> z = torch.randn(3, 3)
            >>> torch.allclose(m.decode(z, steps=8), m.decode(z)[:, :8], atol=1e-6)
            True
        """
        zs = z.split(self.units, dim=-1)
        h = None
        for l in reversed(range(len(self.units))):  # noqa: E741
            inp = zs[l] if h is None else torch.cat([zs[l], h], dim=-1)
            h = F.elu(self.top_down[l](inp))
        if steps is None or steps >= self.max_length:
            seq = self.to_seq(h).view(-1, self.channels, self.max_length)
            return self.decode_steps(seq)
        columns = min(int(steps) + self.out[1].padding[0], self.max_length)
        weight = self.to_seq.weight.view(self.channels, self.max_length, -1)[:, :columns]
        bias = self.to_seq.bias.view(self.channels, self.max_length)[:, :columns]
        seq = F.linear(h, weight.reshape(-1, weight.shape[-1]), bias.reshape(-1))
        return self.decode_steps(seq.view(-1, self.channels, columns))[:, : int(steps)]

    def decode_steps(self, seq: Tensor) -> Tensor:
        """``self.out`` on ``seq [B, C, L]``, as ``[B, L, A+2]``.

        The same weights and arithmetic as ``self.out(seq).transpose(1, 2)``, laid out
        channels-last: the ``kernel_size`` convolution runs as a 2-D one over ``[B, C, 1, L]``
        and the 1x1 one as a matrix product over ``[B, L, C]``. On CPU that is faster forward
        and backward (oneDNN's channels-last kernels; measured in docs/throughput.md), which
        matters because a critic reading macro features decodes a whole batch per SAC update.
        """
        _, conv, _, head = self.out
        h = F.elu(seq).unsqueeze(2).contiguous(memory_format=torch.channels_last)
        h = F.conv2d(h, conv.weight.unsqueeze(2), conv.bias, padding=(0, conv.padding[0]))
        h = F.elu(h).squeeze(2).transpose(1, 2)
        return F.linear(h, head.weight.squeeze(-1), head.bias)

    def forward(self, x: Tensor, sample: bool = True) -> tuple[Tensor, list[Tensor], list[Tensor]]:
        mus, logvars = self.encode(x)
        if sample:
            z = torch.cat(
                [m + torch.randn_like(m) * (0.5 * lv).exp() for m, lv in zip(mus, logvars)], -1
            )
        else:
            z = torch.cat(mus, -1)
        return self.decode(z), mus, logvars


def favae_loss(
    model: FAVAE,
    x: Tensor,
    beta: float = 0.1,
    capacity: Sequence[float] | None = None,
    sample: bool = True,
) -> tuple[Tensor, dict[str, float]]:
    """``recon + beta * sum_l |KL_l - C_l|`` for a batch ``x [B, L, A+2]`` (see module doc).

    Returns the loss and a dict of floats: ``loss``, ``recon``, ``recon_actions``,
    ``recon_onoff``, ``mse`` (normalised units, running steps), ``kl_<l>`` per ladder.

    Examples:
        >>> import torch
        >>> m = FAVAE(2, 8, [2, 1])
        >>> loss, stats = favae_loss(m, torch.zeros(4, 8, 4))
        >>> sorted(k for k in stats if k.startswith("kl_"))
        ['kl_0', 'kl_1']
    """
    A = model.action_dim
    out, mus, logvars = model(x, sample=sample)
    mask = x[..., A : A + 1]
    sq = (out[..., :A] - x[..., :A]).pow(2) * mask
    recon_actions = 0.5 * sq.sum((1, 2)).mean()
    recon_onoff = (
        F.binary_cross_entropy_with_logits(out[..., A:], x[..., A:], reduction="none")
        .sum((1, 2))
        .mean()
    )
    kls = [0.5 * (mu.pow(2) + lv.exp() - 1.0 - lv).sum(-1).mean() for mu, lv in zip(mus, logvars)]
    caps = capacity if capacity is not None else [0.0] * len(kls)
    cap_term = sum((kl - float(c)).abs() for kl, c in zip(kls, caps))
    recon = recon_actions + recon_onoff
    loss = recon + beta * cap_term
    stats = {
        "loss": float(loss.detach()),
        "recon": float(recon.detach()),
        "recon_actions": float(recon_actions.detach()),
        "recon_onoff": float(recon_onoff.detach()),
        "mse": float(sq.sum().detach() / (mask.sum().clamp_min(1.0) * A)),
    }
    stats.update({f"kl_{l}": float(kl.detach()) for l, kl in enumerate(kls)})  # noqa: E741
    return loss, stats
