"""Decoder ceiling: how well the best latent a policy could pick drives a Fetch task.

A latent policy can only do what its decoder can express. This diagnostic measures that
limit directly, with no RL: at every decision point the scripted expert *plans* its next
macro action (it is run forward in the simulator from a saved MuJoCo state, which is then
restored), the plan is encoded to its posterior-mean latent (clamped to the policy's latent
box), decoded, and the decoded chunk (with the decoder's own length) is executed in the real
episode. The same loop run with the raw plan instead of the decoded chunk separates the cost
of acting open-loop in chunks from the cost of the decoder itself.

Plans end where the expert's phase changes (``"phase"``: the ground-truth macro actions) or
after a fixed number of steps (an ``int``), and never run past ``L_max`` or the episode.

Success is the Fetch eval rule (the achieved goal within 5 cm of the desired goal at the
last step), so a ceiling is comparable with the eval success of an EASRL run.

Examples:
    >>> from paper.probes.ceiling import ceiling_rollout
    >>> out = ceiling_rollout("FetchReach", None, seed=0, chunk=5, through="raw")
    >>> out["success"], out["macro_length"]
    (True, 5.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
import torch
from tqdm.auto import tqdm

from easrl.decoders.base import ActionSequenceDecoder
from easrl.demos.macro import build_macro_dataset
from easrl.envs.fetch import DEFAULT_MAX_EPISODE_STEPS, DISTANCE_THRESHOLD, _gym, canonical_fetch_id
from easrl.envs.fetch_experts import FetchExpert, make_fetch_expert
from easrl.errors import SpecMismatchError

__all__ = [
    "ceiling_rollout",
    "decoded_action_range",
    "decoder_ceiling",
    "wilson_interval",
]

FIT_STEPS = 150
"""Adam steps of the latent search of ``through="fitted"``."""

THROUGH = ("raw", "encoded", "fitted")
"""How a plan is executed: itself, through its encoded latent, through the best latent."""

Chunk = int | str
"""``"phase"`` (plan until the expert's phase changes) or a fixed plan length."""


class _SimSnapshot:
    """Save and restore the full integration state of a MuJoCo model/data pair."""

    def __init__(self, model: Any, data: Any) -> None:
        self.model, self.data = model, data
        self.spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state = np.empty(mujoco.mj_stateSize(model, self.spec))

    def save(self) -> None:
        mujoco.mj_getState(self.model, self.data, self.state, self.spec)

    def restore(self) -> None:
        mujoco.mj_setState(self.model, self.data, self.state, self.spec)
        mujoco.mj_forward(self.model, self.data)


def _obs_tensors(obs: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    return (
        torch.as_tensor(obs["observation"], dtype=torch.float32),
        torch.as_tensor(obs["desired_goal"], dtype=torch.float32),
    )


def _plan(
    raw: Any, snapshot: _SimSnapshot, expert: FetchExpert, obs: dict, chunk: Chunk, horizon: int
) -> torch.Tensor:
    """The expert's next macro action ``[n, A]``, simulated and then undone."""
    snapshot.save()
    actions: list[torch.Tensor] = []
    first_phase = None
    for _ in range(horizon):
        action, phase = expert.act(*_obs_tensors(obs))
        if chunk == "phase":
            if first_phase is None:
                first_phase = int(phase)
            elif int(phase) != first_phase:
                break
        actions.append(action.clamp(-1.0, 1.0))
        if chunk != "phase" and len(actions) >= int(chunk):
            break
        obs, *_ = raw.step(actions[-1].numpy().astype(np.float64))
    snapshot.restore()
    return torch.stack(actions)


def _fit_latent(
    decoder: ActionSequenceDecoder,
    seq: torch.Tensor,
    z0: torch.Tensor,
    latent_bound: float,
    steps: int = FIT_STEPS,
) -> torch.Tensor:
    """The latent in the box whose decoding best matches ``seq [1, L, A+2]`` (Adam from ``z0``).

    Loss: squared error on the planned steps (normalised units) plus the on/off
    cross-entropy, i.e. the FAVAE's reconstruction term; ``z = bound * tanh(u)``.
    """
    A = decoder.action_dim
    mask = seq[..., A : A + 1]
    u = torch.atanh((z0 / latent_bound).clamp(-0.999, 0.999)).clone().requires_grad_(True)
    opt = torch.optim.Adam([u], lr=0.05)
    best, best_loss = z0, float("inf")
    with torch.enable_grad():
        for _ in range(steps + 1):
            z = latent_bound * torch.tanh(u)
            out = decoder.decode_raw(z)
            sq = ((out[..., :A] - seq[..., :A]) ** 2 * mask).sum()
            onoff = torch.nn.functional.binary_cross_entropy_with_logits(
                out[..., A:], seq[..., A:], reduction="sum"
            )
            loss = 0.5 * sq + onoff
            if float(loss.detach()) < best_loss:  # the start (the encoding) counts too
                best, best_loss = z.detach(), float(loss.detach())
            # gradients for the latent only: the decoder's weights stay untouched
            (u.grad,) = torch.autograd.grad(loss, [u])
            opt.step()
    return best


def _through_decoder(
    decoder: ActionSequenceDecoder, plan: torch.Tensor, latent_bound: float, fit: bool
) -> tuple[torch.Tensor, float]:
    """Encode ``plan`` (posterior mean, clamped to the latent box; refined by
    :func:`_fit_latent` with ``fit``), decode; returns (chunk, MSE on the plan's steps)."""
    seq = build_macro_dataset(
        [plan],
        [[]],
        max_length=decoder.max_length,
        mean=decoder.action_mean,
        std=decoder.action_std,
    ).sequences
    with torch.no_grad():
        z = decoder.encode(seq).clamp(-latent_bound, latent_bound)
    if fit:
        z = _fit_latent(decoder, seq, z, latent_bound)
    with torch.no_grad():
        actions, length = decoder.decode(z)
    n = min(plan.shape[0], decoder.max_length)
    mse = float(((actions[0, :n] - plan[:n]) ** 2).mean())
    return actions[0, : int(length[0])], mse


def ceiling_rollout(
    env_id: str,
    decoder: ActionSequenceDecoder | None,
    seed: int,
    chunk: Chunk = "phase",
    through: str = "encoded",
    latent_bound: float = 3.0,
    max_episode_steps: int = DEFAULT_MAX_EPISODE_STEPS,
) -> dict[str, Any]:
    """One episode of the expert acting through chunks; returns its stats.

    Args:
        env_id: a Fetch task (``"FetchPickAndPlace"``...); its own scripted expert plans.
        decoder: the decoder to pass plans through (it must have ``encode``), or ``None``
            with ``through="raw"``.
        seed: the episode's reset seed.
        chunk: ``"phase"`` or a fixed plan length (see the module docstring).
        through: ``"raw"`` (the plan itself), ``"encoded"`` (encode -> decode) or
            ``"fitted"`` (the latent in the box whose decoding best matches the plan: the
            decoder's expressive ceiling, found by gradient descent from the encoding).
        latent_bound: latents are clamped to ``[-latent_bound, latent_bound]`` (the
            policy's action box, ``action_space.latent_low/high``).
        max_episode_steps: the episode length (Fetch: 50).

    Returns:
        ``success`` (bool), ``macro_length`` (mean executed chunk length), ``n_macros``,
        ``plan_length`` (mean planned length) and, through a decoder, ``mse`` (mean squared
        error between decoded and planned actions over the planned steps).
    """
    if through not in THROUGH:
        raise ValueError(f"through must be one of {THROUGH}, got {through!r}")
    if chunk != "phase" and (not isinstance(chunk, int) or chunk < 1):
        raise ValueError(f"chunk must be 'phase' or a positive int, got {chunk!r}")
    if through != "raw":
        if decoder is None or not hasattr(decoder, "encode"):
            raise SpecMismatchError(
                f"through={through!r} needs a decoder with an encoder (a FAVAEDecoder); "
                "pass through='raw' to measure raw chunks"
            )
        if decoder.action_dim != 4:
            raise SpecMismatchError(
                f"Fetch actions have 4 channels, the decoder has {decoder.action_dim}; use a "
                "decoder fitted on Fetch demos"
            )
    env_id = canonical_fetch_id(env_id)
    env = _gym().make(env_id, max_episode_steps=max_episode_steps)
    try:
        raw = env.unwrapped
        snapshot = _SimSnapshot(raw.model, raw.data)
        expert = make_fetch_expert(env_id)
        obs, _ = env.reset(seed=int(seed))
        horizon_cap = decoder.max_length if decoder is not None else max_episode_steps
        t, lengths, plan_lengths, errors = 0, [], [], []
        while t < max_episode_steps:
            horizon = min(horizon_cap, max_episode_steps - t)
            plan = _plan(raw, snapshot, expert, obs, chunk, horizon)
            plan_lengths.append(plan.shape[0])
            if through != "raw":
                actions, mse = _through_decoder(decoder, plan, latent_bound, through == "fitted")
                errors.append(mse)
            else:
                actions = plan
            actions = actions[: max_episode_steps - t]
            for a in actions:
                obs, *_ = raw.step(a.numpy().astype(np.float64))
            t += actions.shape[0]
            lengths.append(int(actions.shape[0]))
        dist = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])
        out: dict[str, Any] = {
            "success": bool(dist < DISTANCE_THRESHOLD),
            "macro_length": float(np.mean(lengths)),
            "n_macros": len(lengths),
            "plan_length": float(np.mean(plan_lengths)),
        }
        if errors:
            out["mse"] = float(np.mean(errors))
        return out
    finally:
        env.close()


def decoder_ceiling(
    decoder: ActionSequenceDecoder | None,
    env_ids: Sequence[str] = ("FetchReach", "FetchPush", "FetchPickAndPlace"),
    chunks: Sequence[Chunk] = ("phase", 10, 5),
    n_episodes: int = 20,
    seed: int = 0,
    latent_bound: float = 3.0,
    through: Sequence[str] = THROUGH,
    progress: bool = False,
) -> list[dict[str, Any]]:
    """Success of the expert through raw chunks and through ``decoder``, per task and chunk.

    Returns one row per (task, chunk, through) with ``success`` (rate), its 95% Wilson
    interval ``ci_low``/``ci_high``, the mean ``macro_length``, ``plan_length`` and, through
    the decoder, ``mse``; the episodes use reset seeds ``seed .. seed + n_episodes - 1``
    for every row, so rows differ only in how the plans are executed.

    Examples:
        >>> rows = decoder_ceiling(None, ["FetchReach"], [5], n_episodes=2, through=("raw",))
        >>> rows[0]["through"], rows[0]["success"]
        ('raw', 1.0)
    """
    jobs = [(e, c, w) for e in env_ids for c in chunks for w in through]
    rows: list[dict[str, Any]] = []
    bar = tqdm(total=len(jobs) * n_episodes, disable=not progress, desc="decoder ceiling")
    for env_id, chunk, how in jobs:
        eps = []
        for i in range(n_episodes):
            eps.append(ceiling_rollout(env_id, decoder, seed + i, chunk, how, latent_bound))
            bar.update(1)
        k = sum(e["success"] for e in eps)
        low, high = wilson_interval(k, n_episodes)
        row = {
            "env": canonical_fetch_id(env_id),
            "chunk": str(chunk),
            "through": how,
            "episodes": n_episodes,
            "success": k / n_episodes,
            "ci_low": low,
            "ci_high": high,
            "macro_length": float(np.mean([e["macro_length"] for e in eps])),
            "plan_length": float(np.mean([e["plan_length"] for e in eps])),
        }
        if how != "raw":
            row["mse"] = float(np.mean([e["mse"] for e in eps]))
        rows.append(row)
    bar.close()
    return rows


def decoded_action_range(
    decoder: ActionSequenceDecoder,
    latent_bound: float = 3.0,
    n: int = 4096,
    seed: int = 0,
    quantiles: Sequence[float] = (0.01, 0.99),
) -> dict[str, list[float]]:
    """What a decoder can command at all: quantiles of its executed actions per channel
    over latents drawn uniformly from the policy's box, plus the decoded lengths' (their
    quantiles, mean, and ``length_short``: the share of latents that decode to 1-2 steps).

    A channel whose range is far narrower than the env's bounds (Fetch: [-1, 1]) cannot be
    driven at full speed by any latent policy. A policy whose executed macros are much
    shorter than ``length_mean`` has sought out the decoder's rare short macros.

    Examples:
        >>> from easrl.decoders.favae import FAVAEDecoder
        >>> r = decoded_action_range(FAVAEDecoder(action_dim=2, max_length=6, units=[2, 1]))
        >>> sorted(r), len(r["low"])
        (['high', 'length_high', 'length_low', 'length_mean', 'length_short', 'low'], 2)
    """
    gen = torch.Generator().manual_seed(int(seed))
    z = (torch.rand(int(n), decoder.latent_dim, generator=gen) * 2 - 1) * latent_bound
    with torch.no_grad():
        actions, length = decoder.decode(z)
    running = torch.arange(decoder.max_length)[None, :] < length[:, None]
    executed = actions[running]  # [steps, A]
    q = torch.tensor(list(quantiles), dtype=executed.dtype)
    per_channel = torch.quantile(executed, q, dim=0)
    lengths = torch.quantile(length.to(torch.float32), q)
    return {
        "low": [round(float(x), 3) for x in per_channel[0]],
        "high": [round(float(x), 3) for x in per_channel[-1]],
        "length_low": float(lengths[0]),
        "length_high": float(lengths[-1]),
        "length_mean": round(float(length.to(torch.float32).mean()), 2),
        "length_short": round(float((length <= 2).to(torch.float32).mean()), 4),
    }


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a success rate.

    Examples:
        >>> tuple(round(x, 3) for x in wilson_interval(10, 20))
        (0.299, 0.701)
    """
    if n <= 0:
        raise ValueError(f"n must be >= 1, got {n}")
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)
