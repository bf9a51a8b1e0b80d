"""Benchmark ContinuousWorld (steps/s) against FetchReach-v4, on one core.

ContinuousWorld at N = 1, 64, 1024 worlds: ``env.rollout`` with a constant and with a
random (``env.rand_action``) policy, and ``env.step_chunk`` (the transform's fast path).
FetchReach-v4 for scale: TorchRL ``GymEnv("FetchReach-v4")`` through ``rollout`` and the
raw gymnasium env stepped by hand. One table; the ratio column is relative to the TorchRL
``GymEnv`` FetchReach rollout.

With ``env.experts=true`` it also prints each scripted expert's success rate, episode length
and number of action switches over ``env.episodes`` batched episodes.

Usage (options: the ``env:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py env                       # full run (about a minute)
    python scripts/benchmark.py env quick=true            # smoke run (seconds)
    python scripts/benchmark.py env quick=true env.fetch=false env.experts=true
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402


def _rate(fn: Callable[[], int], repeats: int) -> float:
    """Best steps/s of ``repeats`` timed calls of ``fn`` (which returns its step count)."""
    fn()  # warm-up
    best = 0.0
    for _ in range(repeats):
        t0 = time.perf_counter()
        steps = fn()
        best = max(best, steps / (time.perf_counter() - t0))
    return best


def cw_rollout_rate(variant: str, n: int, steps: int, policy: str, repeats: int) -> float:
    """ContinuousWorld ``env.rollout`` steps/s (``policy``: "constant" or "random")."""
    from easrl.envs.continuous_world import ContinuousWorldEnv

    env = ContinuousWorldEnv(variant, batch_size=[n])
    env.set_seed(0)
    action = torch.full((n, 2), 0.3)

    def constant(td):
        return td.set("action", action)

    pol = constant if policy == "constant" else None

    def run() -> int:
        return env.rollout(steps, pol, break_when_any_done=False).numel()

    return _rate(run, repeats)


def cw_chunk_rate(variant: str, n: int, steps: int, chunk: int, repeats: int) -> float:
    """ContinuousWorld ``env.step_chunk`` steps/s (chunks of ``chunk`` random actions)."""
    from easrl.envs.continuous_world import ContinuousWorldEnv

    env = ContinuousWorldEnv(variant, batch_size=[n])
    env.set_seed(0)
    g = torch.Generator().manual_seed(0)
    actions = torch.rand(n, chunk, 2, generator=g) * 2 - 1
    lengths = torch.full((n,), chunk, dtype=torch.int64)
    n_chunks = max(1, steps // chunk)

    def run() -> int:
        td = env.reset()
        executed = 0
        for _ in range(n_chunks):
            out = env.step_chunk(td, actions, lengths)
            executed += int(out["chunk_length"].sum())
            done = out["done"]
            if done.any():
                td = env.reset(out.set("_reset", done))
        return executed

    return _rate(run, repeats)


def _make_fetch():
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    return gym


def fetch_gymenv_rate(steps: int, repeats: int) -> float:
    """TorchRL ``GymEnv("FetchReach-v4")`` rollout steps/s (random actions)."""
    _make_fetch()
    from torchrl.envs import GymEnv

    env = GymEnv("FetchReach-v4")
    env.set_seed(0)

    def run() -> int:
        return env.rollout(steps, break_when_any_done=False).numel()

    rate = _rate(run, repeats)
    env.close()
    return rate


def fetch_raw_rate(steps: int, repeats: int) -> float:
    """Raw gymnasium FetchReach-v4 stepped by hand (random actions), steps/s."""
    gym = _make_fetch()
    env = gym.make("FetchReach-v4")
    env.reset(seed=0)
    env.action_space.seed(0)

    def run() -> int:
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        return steps

    rate = _rate(run, repeats)
    env.close()
    return rate


def run_benchmarks(
    quick: bool = False,
    variant: str = "DownAndUp",
    sizes: Sequence[int] = (1, 64, 1024),
    chunk: int = 20,
    fetch: bool = True,
) -> list[dict]:
    """All measurements as rows ``{"env", "method", "N", "steps_per_s"}``."""
    repeats = 1 if quick else 3
    rows = []
    for n in sizes:
        steps = (50 if quick else 400) if n <= 64 else (20 if quick else 200)
        name = f"ContinuousWorld-{variant}"
        for policy in ("constant", "random"):
            rate = cw_rollout_rate(variant, n, steps, policy, repeats)
            rows.append(dict(env=name, method=f"rollout ({policy} policy)", N=n, steps_per_s=rate))
        rate = cw_chunk_rate(variant, n, steps * 2, chunk, repeats)
        rows.append(dict(env=name, method=f"step_chunk (L={chunk})", N=n, steps_per_s=rate))
    if fetch:
        steps = 100 if quick else 1000
        rows.append(
            dict(
                env="FetchReach-v4",
                method="TorchRL GymEnv rollout",
                N=1,
                steps_per_s=fetch_gymenv_rate(steps, repeats),
            )
        )
        rows.append(
            dict(
                env="FetchReach-v4",
                method="raw gymnasium, by hand",
                N=1,
                steps_per_s=fetch_raw_rate(steps, repeats),
            )
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """Markdown table; ratios are relative to the FetchReach GymEnv rollout when present."""
    ref = next((r["steps_per_s"] for r in rows if r["method"] == "TorchRL GymEnv rollout"), None)
    head = "| env | method | N | steps/s | x FetchReach GymEnv |\n|---|---|---:|---:|---:|"
    lines = [head]
    for r in rows:
        ratio = f"{r['steps_per_s'] / ref:,.1f}" if ref else "-"
        lines.append(
            f"| {r['env']} | {r['method']} | {r['N']} | {r['steps_per_s']:,.0f} | {ratio} |"
        )
    return "\n".join(lines)


def expert_table(n_episodes: int, seed: int) -> str:
    """Markdown table of every ContinuousWorld expert's statistics."""
    from easrl.envs.continuous_world import VARIANTS
    from easrl.envs.cw_experts import evaluate_continuous_world_expert

    lines = [
        "| variant | success | mean length | max length | switches/demo | y_acc range |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for variant in VARIANTS:
        st = evaluate_continuous_world_expert(variant, n_episodes=n_episodes, seed=seed)
        lines.append(
            f"| {variant} | {st['success_rate']:.2f} | {st['mean_length']:.1f} | "
            f"{st['max_length']:.0f} | {st['mean_phase_changes']:.2f} | "
            f"[{st['min_y_acc']:g}, {st['max_y_acc']:g}], min abs {st['min_abs_y_acc']:g} |"
        )
    return "\n".join(lines)


def main(options: Mapping[str, Any], quick: bool = False) -> list[dict]:
    """Run the env benchmark with the ``env:`` options of ``conf/benchmark.yaml``."""
    rows = run_benchmarks(
        quick, options["variant"], list(options["sizes"]), int(options["chunk"]), options["fetch"]
    )
    print(format_table(rows))
    if options["experts"]:
        print()
        print(expert_table(int(options["episodes"]), int(options["seed"])))
    if options["json"]:
        path = str(options["json"])
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w") as f:
            json.dump(rows, f, indent=2)
    return rows
