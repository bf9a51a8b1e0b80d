"""Benchmark one SAC gradient update per critic input, against the plain latent critic.

A critic that scores a latent by its decoded macro action (``algo.critic.input=macro``, the
Fetch default) runs the FAVAE decoder inside every update: once for the actor's fresh
latents (with a backward pass through it) and once for the target's next latents. This
prints the cost of each critic input relative to the plain ``z`` critic, in the same run,
and the cost of a critic-only update (the skipped actor steps of ``algo.schedule.actor_every``).

Usage (options: the ``sac:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py sac [sac.decoder=PATH] [sac.batch=256] [sac.updates=40]

Without ``sac.decoder`` it uses an untrained FAVAE of the FetchReach default's size (4-D
actions, L_max 50, ladder [4, 2, 1]): the cost does not depend on the weights, and it runs
on a fresh machine in seconds.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDict
from torchrl.data import Bounded

from easrl.agents.sac import make_sac
from easrl.agents.sub_macro import MACRO_FEATURES_KEY
from easrl.config import SACConfig

OBS = {"observation": 10, "desired_goal": 3, "achieved_goal": 3}  # FetchReach's keys


def _decoder(path: str | None):
    if path:
        from easrl.decoders.base import load_decoder

        return load_decoder(path)
    from easrl.decoders.favae import FAVAEDecoder

    return FAVAEDecoder(
        action_dim=4,
        max_length=50,
        units=[4, 2, 1],
        channels=32,
        kernel_size=5,
        hidden=128,
        mean=[0.0] * 4,
        std=[0.5] * 4,
        action_low=[-1.0] * 4,
        action_high=[1.0] * 4,
    )


def _batch(spec, batch: int, latent_dim: int) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    td = TensorDict({k: torch.randn(batch, n, generator=g) for k, n in OBS.items()}, [batch])
    td["action"] = (torch.rand(batch, latent_dim, generator=g) * 2 - 1) * 3
    for k, n in OBS.items():
        td["next", k] = torch.randn(batch, n, generator=g)
    td["next", "reward"] = -torch.rand(batch, 1, generator=g)
    td["next", "chunk_length"] = torch.randint(1, 9, (batch, 1), generator=g)
    td["next", "done"] = torch.zeros(batch, 1, dtype=torch.bool)
    td["next", "terminated"] = torch.zeros(batch, 1, dtype=torch.bool)
    return td


def main(options: Mapping[str, Any], quick: bool = False) -> list[tuple[str, float]]:
    """Run the SAC-update benchmark with the ``sac:`` options of ``conf/benchmark.yaml``."""
    batch, updates = int(options["batch"]), 10 if quick else int(options["updates"])
    torch.manual_seed(0)
    dec = _decoder(options["decoder"])
    spec = Bounded(-3.0, 3.0, shape=(dec.latent_dim,))
    rows = []
    macro = {"macro_decoder": dec, "macro_only": True, "precomputed_features": True}
    for name, kwargs, update_actor in [
        ("latent (z only)", {}, True),
        ("latent+macro", {"macro_decoder": dec}, True),
        ("macro + sub-macro data", macro, True),
        ("  the same, critic only", macro, False),  # the skipped steps of algo.schedule.actor_every
    ]:
        agent = make_sac(OBS, spec, SACConfig(batch_size=batch), **kwargs)
        td = _batch(spec, batch, dec.latent_dim)
        if kwargs.get("precomputed_features"):
            # replayed transitions carry their macro features (pieces have no z)
            td[MACRO_FEATURES_KEY] = torch.randn(batch, dec.action_dim + 1)
        for _ in range(3):
            agent.update(td, update_actor=update_actor)
        start = time.perf_counter()
        for _ in range(updates):
            agent.update(td, update_actor=update_actor)
        rows.append((name, (time.perf_counter() - start) / updates * 1e3))
    base = rows[0][1]
    print(
        f"SAC update, batch {batch}, {torch.get_num_threads()} thread(s), "
        f"latent {dec.latent_dim}, L_max {dec.max_length}"
    )
    print(f"{'critic input':<26}{'ms/update':>10}{'vs latent':>11}")
    for name, ms in rows:
        print(f"{name:<26}{ms:>10.1f}{ms / base:>10.2f}x")
    return rows
