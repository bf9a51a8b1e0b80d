"""The segmentation's window autoencoder and its hand-written Adam trainer.

Algorithm 1 (:mod:`easrl.demos.segmentation`) trains one tiny MLP autoencoder per window
length on the flattened action windows of all demos and cuts where the encoded features of
consecutive windows jump. The model is so small that autograd's graph and per-parameter
optimiser steps dominate its cost, so :class:`AdamTrainer` writes the gradients out by hand
on one flat parameter buffer (torch's Adam update, to about 1e-7).

Examples:
    >>> import torch
    >>> ae = WindowAutoencoder(in_dim=8, n_features=4)
    >>> trainer = AdamTrainer(ae, lr=1e-2)
    >>> x = torch.randn(64, 8)
    >>> first = trainer.step(x)
    >>> all(trainer.step(x) <= first for _ in range(50))
    True
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


class WindowAutoencoder(nn.Module):
    """A small MLP autoencoder over flattened action windows ``[N, window * action_dim]``.

    Examples:
        >>> import torch
        >>> ae = WindowAutoencoder(in_dim=8, n_features=4)
        >>> ae.encode(torch.zeros(3, 8)).shape
        torch.Size([3, 4])
    """

    def __init__(self, in_dim: int, n_features: int = 4, hidden: int = 32) -> None:
        super().__init__()
        self.encoder = nn.Sequential(
            nn.Linear(in_dim, hidden), nn.Tanh(), nn.Linear(hidden, n_features)
        )
        self.decoder = nn.Sequential(
            nn.Linear(n_features, hidden), nn.Tanh(), nn.Linear(hidden, in_dim)
        )

    def encode(self, x: Tensor) -> Tensor:
        return self.encoder(x)

    def forward(self, x: Tensor) -> Tensor:
        return self.decoder(self.encoder(x))


class AdamTrainer:
    """Adam (torch's update, default betas and eps) on a :class:`WindowAutoencoder`'s
    squared reconstruction error, with the gradients written out by hand and every parameter
    a view of one flat buffer: about 30 small tensor operations per step instead of
    autograd's graph and eight per-parameter updates, which dominate the cost of so small a
    model (a few times faster per step on one core).

    Examples:
        >>> import torch
        >>> ae = WindowAutoencoder(in_dim=6, n_features=2)
        >>> trainer = AdamTrainer(ae, lr=1e-2)
        >>> loss = trainer.step(torch.zeros(4, 6))
        >>> trainer.write_back()
    """

    def __init__(self, model: WindowAutoencoder, lr: float) -> None:
        self.model = model
        self.params = [
            model.encoder[0].weight,
            model.encoder[0].bias,
            model.encoder[2].weight,
            model.encoder[2].bias,
            model.decoder[0].weight,
            model.decoder[0].bias,
            model.decoder[2].weight,
            model.decoder[2].bias,
        ]
        sizes = [p.numel() for p in self.params]
        self.flat = torch.cat([p.detach().reshape(-1) for p in self.params])
        self.grad = torch.zeros_like(self.flat)
        self.p = [v.view_as(p) for v, p in zip(self.flat.split(sizes), self.params)]
        self.g = [v.view_as(p) for v, p in zip(self.grad.split(sizes), self.params)]
        self.m = torch.zeros_like(self.flat)
        self.v = torch.zeros_like(self.flat)
        self.lr, self.betas, self.eps, self.t = lr, (0.9, 0.999), 1e-8, 0

    def step(self, x: Tensor) -> float:
        """One Adam step on the batch ``x``; returns the batch's mean squared error."""
        w1, b1, w2, b2, w3, b3, w4, b4 = self.p
        gw1, gb1, gw2, gb2, gw3, gb3, gw4, gb4 = self.g
        h1 = torch.addmm(b1, x, w1.t()).tanh_()
        z = torch.addmm(b2, h1, w2.t())
        h2 = torch.addmm(b3, z, w3.t()).tanh_()
        diff = torch.addmm(b4, h2, w4.t()).sub_(x)
        loss = float(diff.square().mean())
        dy = diff.mul_(2.0 / diff.numel())
        torch.mm(dy.t(), h2, out=gw4)
        torch.sum(dy, 0, out=gb4)
        da3 = dy.mm(w4).mul_(h2.square().neg_().add_(1.0))
        torch.mm(da3.t(), z, out=gw3)
        torch.sum(da3, 0, out=gb3)
        dz = da3.mm(w3)
        torch.mm(dz.t(), h1, out=gw2)
        torch.sum(dz, 0, out=gb2)
        da1 = dz.mm(w2).mul_(h1.square().neg_().add_(1.0))
        torch.mm(da1.t(), x, out=gw1)
        torch.sum(da1, 0, out=gb1)
        beta1, beta2 = self.betas
        self.t += 1
        self.m.mul_(beta1).add_(self.grad, alpha=1.0 - beta1)
        self.v.mul_(beta2).addcmul_(self.grad, self.grad, value=1.0 - beta2)
        denom = (self.v.sqrt() / math.sqrt(1.0 - beta2**self.t)).add_(self.eps)
        self.flat.addcdiv_(self.m, denom, value=-self.lr / (1.0 - beta1**self.t))
        return loss

    def write_back(self) -> None:
        """Copy the trained parameters into the model."""
        with torch.no_grad():
            for param, value in zip(self.params, self.p):
                param.copy_(value)
