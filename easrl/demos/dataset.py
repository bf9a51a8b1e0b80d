"""Demonstration datasets: collect them from a scripted expert, save, load, validate.

:func:`collect_demos` runs a scripted expert in an env and records whole episodes as a
:class:`DemoDataset` (a flat TensorDict of transitions plus metadata). The dataset's layout
and folder format (:meth:`DemoDataset.save` / :meth:`DemoDataset.load`, never unpickling)
are :mod:`easrl.demos.storage`'s; reading users' own demo files for segmentation
(:func:`load_action_episodes`, the accepted formats) and checking their action bounds
(:func:`check_action_bounds`) are :mod:`easrl.demos.loaders`'. All of them are importable
from here.

Examples:
    >>> import tempfile, torch
    >>> from easrl.demos.dataset import load_action_episodes
    >>> path = tempfile.mkdtemp() + "/demos.pt"
    >>> torch.save([torch.zeros(5, 2), torch.ones(7, 2)], path)
    >>> [e.shape[0] for e in load_action_episodes(path, min_length=4)]
    [5, 7]
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, GymLikeEnv, TransformedEnv
from torchrl.envs.batched_envs import BatchedEnvBase

from easrl.demos.loaders import check_action_bounds, load_action_episodes
from easrl.demos.storage import FORMAT, DemoDataset

__all__ = [
    "FORMAT",
    "DemoDataset",
    "check_action_bounds",
    "collect_demos",
    "load_action_episodes",
]


def _env_name(env: EnvBase) -> str:
    """Best-effort name of an env (gymnasium id, or class + variant)."""
    while isinstance(env, TransformedEnv):
        env = env.base_env
    if isinstance(env, BatchedEnvBase):
        fns = env.create_env_fn
        fn = fns[0] if isinstance(fns, Sequence) else fns
        args = getattr(fn, "args", ())
        if args and isinstance(args[0], str):  # make_fetch_env's partial(_make_single, id, ...)
            return args[0]
        return type(env).__name__
    if isinstance(env, GymLikeEnv):
        spec = getattr(getattr(env, "_env", None), "spec", None)
        if spec is not None:
            return str(spec.id)
    variant = getattr(env, "variant", None)
    return type(env).__name__ + (f"-{variant}" if variant else "")


def _action_spec_meta(env: EnvBase) -> dict[str, Any]:
    spec = getattr(env, "action_spec_unbatched", None)
    if spec is None:  # pragma: no cover - older torchrl
        spec = env.action_spec
        for _ in env.batch_size:
            spec = spec[0]
    meta: dict[str, Any] = {"shape": list(spec.shape), "dtype": str(spec.dtype).split(".")[-1]}
    space = getattr(spec, "space", None)
    low = getattr(space, "low", None)
    high = getattr(space, "high", None)
    meta["low"] = None if low is None else low.reshape(-1).tolist()
    meta["high"] = None if high is None else high.reshape(-1).tolist()
    return meta


def _default_success(env_name: str) -> Callable[[TensorDictBase], torch.Tensor]:
    def success(last: TensorDictBase) -> torch.Tensor:
        nxt = last.get("next")
        if "is_success" in nxt.keys():
            return nxt.get("is_success").reshape(last.batch_size).bool()
        if "Fetch" in env_name and "achieved_goal" in nxt.keys():
            from easrl.envs.fetch import fetch_is_success

            return fetch_is_success(nxt.get("achieved_goal"), nxt.get("desired_goal"))
        term = nxt.get("terminated").reshape(last.batch_size)
        trunc = nxt.get("truncated", torch.zeros_like(term)).reshape(last.batch_size)
        return term & ~trunc

    return success


def collect_demos(
    env: EnvBase,
    expert: Callable[[TensorDictBase], TensorDictBase],
    n_episodes: int,
    seed: int | None,
    progress: bool = True,
    env_name: str | None = None,
    expert_name: str | None = None,
    max_steps: int = 100_000,
    success_fn: Callable[[TensorDictBase], torch.Tensor] | None = None,
) -> DemoDataset:
    """Run ``expert`` in ``env`` for ``n_episodes`` whole episodes and record them.

    A batched env (``batch_size [N]``, e.g. ContinuousWorld or a ``SerialEnv``) runs N
    episodes at once; a world that finishes starts the next episode (partial reset).
    Exactly the first ``n_episodes`` episodes *started* are kept (in start order), so
    short episodes are not favoured; worlds with nothing left to do idle, unrecorded.

    Args:
        env: a TorchRL env with no batch dims or one (``[N]``).
        expert: a TensorDict-in/out policy writing ``"action"`` (and ideally
            ``"expert_phase"``).
        n_episodes: how many episodes to record.
        seed: seeds the env (``env.set_seed``) and torch; ``None`` leaves them.
        progress: show a tqdm bar (in a log that is not a terminal, at most one update
            every 30 s).
        env_name: recorded in the metadata (default: read from the env).
        expert_name: recorded in the metadata (default: the expert's class name).
        max_steps: safety limit on env steps (an episode that never ends is an error).
        success_fn: ``f(last_step_td) -> bool [B]`` scoring each episode's last
            transition. Default: ``("next", "is_success")`` if present; for Fetch, the
            final achieved goal within 5 cm of the goal; otherwise terminated and not
            truncated.

    Examples:
        >>> from easrl.envs.fetch import make_fetch_env
        >>> from easrl.envs.fetch_experts import make_fetch_expert
        >>> env = make_fetch_env("FetchReach-v4", max_episode_steps=10)
        >>> demos = collect_demos(env, make_fetch_expert("FetchReach-v4"), 2, seed=0,
        ...                       progress=False)
        >>> demos.td.batch_size, demos.meta["success_rate"]
        (torch.Size([20]), 1.0)
    """
    if int(n_episodes) < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if len(env.batch_size) > 1:
        raise ValueError(
            f"collect_demos supports envs with at most one batch dim, got {env.batch_size}; "
            "flatten the batch (e.g. one SerialEnv of all workers)"
        )
    n_episodes = int(n_episodes)
    env_name = env_name or _env_name(env)
    if seed is not None:
        torch.manual_seed(int(seed))
        env.set_seed(int(seed))
    batched = len(env.batch_size) == 1
    n_worlds = env.batch_size[0] if batched else 1

    bar = None
    if progress:
        from tqdm.auto import tqdm

        interactive = sys.stderr.isatty()
        bar = tqdm(
            total=n_episodes,
            desc=f"demos {env_name}",
            unit="ep",
            mininterval=0.1 if interactive else 30.0,
        )

    current = torch.arange(n_worlds)  # episode id each world is running
    next_id = n_worlds
    finished = torch.zeros(n_episodes + n_worlds, dtype=torch.bool)
    steps: list[TensorDictBase] = []
    ep_ids: list[torch.Tensor] = []
    td = env.reset()
    t = 0
    with torch.no_grad():
        while not bool(finished[:n_episodes].all()):
            if t >= max_steps:
                raise RuntimeError(
                    f"collect_demos: {t} steps ran without finishing {n_episodes} episodes "
                    f"of {env_name}; episodes must end (set max_episode_steps) or raise "
                    "max_steps"
                )
            td = expert(td)
            td_step, td = env.step_and_maybe_reset(td)
            steps.append(td_step.clone() if batched else td_step.clone().unsqueeze(0))
            ep_ids.append(current.clone())
            done = td_step.get(("next", "done")).reshape(n_worlds)
            if done.any():
                for w in done.nonzero().flatten().tolist():
                    ep = int(current[w])
                    if ep < len(finished):
                        finished[ep] = True
                        if bar is not None and ep < n_episodes:
                            bar.update(1)
                    current[w] = next_id
                    next_id += 1
            t += 1
    if bar is not None:
        bar.close()

    stacked = torch.stack(steps, 0)  # [T, N]
    ids = torch.stack(ep_ids, 0)  # [T, N]
    n_t = ids.shape[0]
    flat = stacked.reshape(-1)
    ids_flat = ids.reshape(-1)
    time_flat = torch.arange(n_t).repeat_interleave(n_worlds)
    keep = ids_flat < n_episodes
    order = torch.argsort(ids_flat[keep] * (n_t + 1) + time_flat[keep])
    idx = keep.nonzero().flatten()[order]
    data = flat[idx]
    episode = ids_flat[idx]
    start = torch.zeros(n_episodes, dtype=torch.int64)
    counts = torch.bincount(episode, minlength=n_episodes)
    start[1:] = counts.cumsum(0)[:-1]
    data.set("episode", episode)
    data.set("step", torch.arange(len(idx)) - start[episode])

    last = data[start + counts - 1]
    score = (success_fn or _default_success(env_name))(last)
    meta = {
        "env": env_name,
        "action_spec": _action_spec_meta(env),
        "expert": expert_name or type(expert).__name__,
        "expert_phase_names": list(getattr(expert, "phase_names", []) or []),
        "expert_noise": getattr(expert, "noise", None),
        "seed": seed,
        "n_episodes": n_episodes,
        "n_steps": int(len(idx)),
        "episode_length_mean": float(counts.float().mean()),
        "success_rate": float(score.float().mean()),
        "episode_success": score.bool().tolist(),
    }
    return DemoDataset(data, meta)
