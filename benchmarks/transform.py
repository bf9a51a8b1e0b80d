"""Benchmark LatentActionTransform: primitive env steps per second, against references.

Prints one table with, for each env: the raw gymnasium env stepped by hand (Fetch only),
TorchRL's per-step ``rollout``, TorchRL ``MultiAction`` replaying the same chunks, and
``LatentActionTransform`` (auto path = fast path where one applies, and the forced
generic path), with the ratio of each to the raw rate (Fetch) or to the per-step rollout
(ContinuousWorld, which has no gymnasium counterpart). All methods execute the same fixed
chunk (``ConstantChunkDecoder``), so they do the same physics.

Usage (options: the ``transform:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py transform              # full run (a few minutes)
    python scripts/benchmark.py transform quick=true   # smoke run (seconds)
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Mapping
from types import SimpleNamespace
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402


def _chunk(action_dim: int, length: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return torch.rand(length, action_dim, generator=g) * 2 - 1


def _rates(
    methods: list[tuple[str, Callable[[], int]]], repeats: int
) -> dict[str, tuple[float, float]]:
    """Best (wall-clock, CPU-time) rate of each method.

    Rounds interleave the methods so that load from other processes hits all of them; the
    CPU-time rate (this process only) is the robust number on a shared machine.
    """
    for _, fn in methods:
        fn()  # warm-up
    best = {name: (0.0, 0.0) for name, _ in methods}
    for _ in range(repeats):
        for name, fn in methods:
            t0, c0 = time.perf_counter(), time.process_time()
            steps = fn()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            w, c = best[name]
            best[name] = (max(w, steps / wall), max(c, steps / max(cpu, 1e-9)))
    return best


def _rollout_fn(env, policy, n_outer: int, count_key=None) -> Callable[[], int]:
    def run() -> int:
        data = env.rollout(n_outer, policy, break_when_any_done=False)
        if count_key is None:
            return data.numel()
        return int(data["next", count_key].sum())

    return run


def _const_policy(key: str, value: torch.Tensor):
    def policy(td):
        return td.set(key, value.expand(*td.batch_size, *value.shape).clone())

    return policy


def _cycle_policy(chunk: torch.Tensor):
    state = {"t": 0}

    def policy(td):
        a = chunk[state["t"] % chunk.shape[0]]
        state["t"] += 1
        return td.set("action", a.expand(*td.batch_size, *a.shape).clone())

    return policy


def _transformed_gym(chunk: torch.Tensor):
    import gymnasium_robotics  # noqa: F401
    from torchrl.envs import GymEnv, TransformedEnv

    from easrl.decoders.simple import ConstantChunkDecoder
    from easrl.transform import LatentActionTransform

    dec = ConstantChunkDecoder(chunk, latent_dim=8)
    return TransformedEnv(GymEnv("FetchReach-v4"), LatentActionTransform(dec))


def bench_fetch(num_envs: int, chunk_len: int, n_steps: int, repeats: int) -> list[tuple]:
    import gymnasium as gym
    import gymnasium_robotics  # noqa: F401  (registers Fetch)
    from torchrl.envs import GymEnv, MultiAction, ParallelEnv, TransformedEnv

    from easrl.decoders.simple import ConstantChunkDecoder
    from easrl.transform import LatentActionTransform

    chunk = _chunk(4, chunk_len)
    raw_env = gym.make("FetchReach-v4")
    raw_env.reset(seed=0)

    def raw() -> int:
        acts = chunk.numpy()
        for t in range(n_steps):
            _, _, term, trunc, _ = raw_env.step(acts[t % chunk_len])
            if term or trunc:
                raw_env.reset()
        return n_steps

    def base():
        if num_envs == 1:
            return GymEnv("FetchReach-v4")
        return ParallelEnv(
            num_envs, functools.partial(GymEnv, "FetchReach-v4"), mp_start_method="fork"
        )

    n_outer = max(1, n_steps // (chunk_len * num_envs))
    envs = []
    methods: list[tuple[str, Callable[[], int]]] = [("raw gymnasium (by hand, 1 env)", raw)]
    env = base()
    envs.append(env)
    methods.append(
        (
            "TorchRL GymEnv per-step rollout",
            _rollout_fn(env, _cycle_policy(chunk), n_steps // num_envs),
        )
    )
    env = TransformedEnv(base(), MultiAction(stack_rewards=False))
    envs.append(env)
    ma = _rollout_fn(env, _const_policy("action", chunk), n_outer, None)
    # MultiAction always executes the whole chunk (no done inside: the chunk length divides 50)
    methods.append((f"TorchRL MultiAction (chunks of {chunk_len})", lambda: ma() * chunk_len))
    dec = ConstantChunkDecoder(chunk, latent_dim=8)
    z = torch.zeros(8)
    for execution in ("auto", "generic"):
        env = TransformedEnv(base(), LatentActionTransform(dec, execution=execution))
        envs.append(env)
        name = env.transform._select_path()
        methods.append(
            (
                f"LatentActionTransform ({name} path)",
                _rollout_fn(env, _const_policy("action", z), n_outer, "chunk_length"),
            )
        )
    if num_envs > 1:
        # the faster layout for batches of gym envs: one transform inside each worker
        make = functools.partial(_transformed_gym, chunk)
        env = ParallelEnv(num_envs, make, mp_start_method="fork")
        envs.append(env)
        methods.append(
            (
                "ParallelEnv of (GymEnv + our transform)",
                _rollout_fn(env, _const_policy("action", z), n_outer, "chunk_length"),
            )
        )
    for env in envs:
        env.set_seed(0)
    rates = _rates(methods, repeats)
    for env in envs:
        env.close()
    ref_w, ref_c = rates["raw gymnasium (by hand, 1 env)"]
    # worker processes do the stepping in a ParallelEnv: this process's CPU time says nothing
    return [
        (name, w, w / ref_w, None if num_envs > 1 else c, None if num_envs > 1 else c / ref_c)
        for name, (w, c) in rates.items()
    ]


def bench_cw(num_envs: int, chunk_len: int, n_outer: int, repeats: int) -> list[tuple]:
    from torchrl.envs import MultiAction, TransformedEnv

    from easrl.decoders.simple import ConstantChunkDecoder
    from easrl.envs import make_env
    from easrl.transform import LatentActionTransform

    chunk = _chunk(2, chunk_len)

    def base():
        return make_env("ContinuousWorld-DownOnly", num_envs=num_envs, seed=0)

    env = base()
    methods = [
        ("TorchRL per-step rollout", _rollout_fn(env, _cycle_policy(chunk), n_outer * chunk_len))
    ]
    env = TransformedEnv(base(), MultiAction(stack_rewards=False))
    ma = _rollout_fn(env, _const_policy("action", chunk), n_outer)
    methods.append((f"TorchRL MultiAction (chunks of {chunk_len})", lambda: ma() * chunk_len))
    dec = ConstantChunkDecoder(chunk, latent_dim=8)
    z = torch.zeros(8)
    for execution in ("auto", "generic"):
        env = TransformedEnv(base(), LatentActionTransform(dec, execution=execution))
        name = env.transform._select_path()
        methods.append(
            (
                f"LatentActionTransform ({name} path)",
                _rollout_fn(env, _const_policy("action", z), n_outer, "chunk_length"),
            )
        )
    rates = _rates(methods, repeats)
    ref_w, ref_c = rates["TorchRL per-step rollout"]
    return [(name, w, w / ref_w, c, c / ref_c) for name, (w, c) in rates.items()]


def main(options: Mapping[str, Any], quick: bool = False) -> None:
    """Run the transform benchmark with the ``transform:`` options of ``conf/benchmark.yaml``."""
    args = SimpleNamespace(**dict(options))
    if quick:
        args.fetch_steps, args.parallel_steps, args.cw_outer, args.repeats = 200, 200, 4, 1

    sections = [
        ("FetchReach-v4, 1 env", lambda: bench_fetch(1, args.chunk, args.fetch_steps, args.repeats))
    ]
    if args.parallel:
        sections.append(
            (
                "FetchReach-v4, ParallelEnv of 2",
                lambda: bench_fetch(2, args.chunk, args.parallel_steps, args.repeats),
            )
        )
    if args.cw:
        for n in (64, 1024):
            sections.append(
                (
                    f"ContinuousWorld-DownOnly, N={n}",
                    lambda n=n: bench_cw(n, args.chunk, args.cw_outer, args.repeats),
                )
            )
    print(
        f"chunk length {args.chunk}; rates are primitive env steps per second (best of "
        f"{args.repeats}); wall = elapsed time, CPU = this process's CPU time"
    )
    for title, fn in sections:
        try:
            rows = fn()
        except ImportError as err:
            print(f"\n## {title}: skipped ({err})")
            continue
        ref = "raw gymnasium" if "Fetch" in title else "per-step rollout"
        print(f"\n## {title}  (ratio to {ref})")
        head = ("method", "wall steps/s", "ratio", "CPU steps/s", "ratio")
        print("| {:44s} | {:>12s} | {:>6s} | {:>12s} | {:>6s} |".format(*head))
        print(f"|{'-' * 46}|{'-' * 14}|{'-' * 8}|{'-' * 14}|{'-' * 8}|")
        for name, w, wr, c, cr in rows:
            cpu = f"{c:12,.0f} | {cr:5.2f}x" if c is not None else f"{'n/a':>12s} | {'':6s}"
            print(f"| {name:44s} | {w:12,.0f} | {wr:5.2f}x | {cpu} |")
