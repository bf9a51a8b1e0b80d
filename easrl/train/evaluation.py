"""Deterministic, seeded evaluation of a policy, and the learning-curve plot.

Episodes are counted in primitive steps whatever one policy step executes: the return is
the sum of primitive rewards (evaluate through a transform with ``reward_mode="sum"``), the
macro-action length is the mean ``("next", "chunk_length")`` (1 for primitive actions).

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from easrl.train.evaluation import episode_stats
    >>> nxt = TensorDict({"reward": -torch.ones(3, 1), "done": torch.tensor([[0], [0], [1]]).bool(),
    ...                   "terminated": torch.tensor([[0], [0], [1]]).bool(),
    ...                   "truncated": torch.zeros(3, 1, dtype=torch.bool),
    ...                   "chunk_length": torch.tensor([[2], [4], [3]])}, [3])
    >>> stats = episode_stats(TensorDict({"next": nxt}, [3]))
    >>> stats["return"], stats["env_steps"], stats["macro_length"], stats["success"]
    (-3.0, 9, 3.0, True)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

SuccessFn = Callable[[TensorDictBase], bool]


def terminated_success(last: TensorDictBase) -> bool:
    """Success = the episode *terminated* (reached its goal) rather than being truncated.

    The rule for ContinuousWorld, whose episodes end when the goal disc is reached.
    """
    nxt = last.get("next")
    return bool(nxt.get("terminated", nxt.get("done")).any())


def goal_success(last: TensorDictBase) -> bool:
    """Success = the final ``achieved_goal`` lies within 5 cm of ``desired_goal`` (Fetch)."""
    from easrl.envs.fetch import fetch_is_success

    nxt = last.get("next")
    return bool(fetch_is_success(nxt.get("achieved_goal"), nxt.get("desired_goal")).all())


def default_success(last: TensorDictBase) -> bool:
    """An ``("next", "is_success")`` / ``("next", "success")`` entry if present, else
    :func:`terminated_success`."""
    nxt = last.get("next")
    for key in ("is_success", "success"):
        if key in nxt.keys():
            return bool(nxt.get(key).any())
    return terminated_success(last)


def success_fn_for(env_name: str) -> SuccessFn:
    """The success rule of an easrl env: :func:`goal_success` for Fetch, the task's own
    goal test for another goal-conditioned task (PointMaze: within 0.45 m), else
    :func:`default_success`.

    Examples:
        >>> success_fn_for("FetchReach").__name__
        'goal_success'
        >>> success_fn_for("PointMaze-Medium").__name__
        'goal_success_PointMaze-Medium'
        >>> success_fn_for("ContinuousWorld-DownOnly").__name__
        'default_success'
    """
    from easrl.envs import goal_success_fn, is_fetch, is_goal_conditioned

    if is_fetch(env_name):
        return goal_success
    if not is_goal_conditioned(env_name):
        return default_success
    is_success = goal_success_fn(env_name)

    def success(last: TensorDictBase) -> bool:
        nxt = last.get("next")
        return bool(is_success(nxt.get("achieved_goal"), nxt.get("desired_goal")).all())

    success.__name__ = success.__qualname__ = f"goal_success_{env_name}"
    return success


def episode_stats(
    episode: TensorDictBase, success_fn: SuccessFn = default_success
) -> dict[str, Any]:
    """Return, primitive steps, mean macro length and success of one episode ``[T]``."""
    nxt = episode.get("next")
    lengths = nxt.get("chunk_length", None)
    if lengths is None:
        lengths = torch.ones(episode.shape[0], 1, dtype=torch.long)
    return {
        "return": float(nxt.get("reward").sum()),
        "env_steps": int(lengths.sum()),
        "policy_steps": int(episode.shape[0]),
        "macro_length": float(lengths.float().mean()),
        "success": success_fn(episode[-1]),
    }


def _first_episodes(rollout: TensorDictBase) -> list[TensorDictBase]:
    """Each env's first episode from a ``[N, T]`` (or ``[T]``) rollout."""
    if rollout.ndim == 1:
        rollout = rollout.unsqueeze(0)
    rollout = rollout.reshape(-1, rollout.shape[-1])
    episodes = []
    for i in range(rollout.shape[0]):
        done = rollout[i].get(("next", "done")).reshape(-1)
        ends = torch.nonzero(done).flatten()
        end = int(ends[0]) + 1 if len(ends) else rollout.shape[-1]
        episodes.append(rollout[i, :end])
    return episodes


def rollout_episodes(
    env: EnvBase,
    policy: Callable,
    n_episodes: int,
    seed: int,
    max_policy_steps: int,
    progress: bool = False,
) -> list[TensorDictBase]:
    """Run ``n_episodes`` deterministic episodes (the policy's mode), seeded by ``seed``.

    Each is one env's first episode, a ``[T]`` tensordict of policy steps; batched envs
    (``batch_size [N]``) run ``N`` episodes at a time. :func:`evaluate` summarises them;
    a probe can read them whole.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl.envs.utils import RandomPolicy
        >>> env = GymEnv("Pendulum-v1")
        >>> episodes = rollout_episodes(env, RandomPolicy(env.action_spec), 2, 0, 5)
        >>> [ep.shape for ep in episodes]
        [torch.Size([5]), torch.Size([5])]
    """
    from tqdm.auto import tqdm

    env.set_seed(int(seed))
    per_call = max(1, int(torch.Size(env.batch_size).numel()))
    episodes: list[TensorDictBase] = []
    bar = tqdm(total=n_episodes, desc="evaluate", disable=not progress, leave=False)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        while len(episodes) < n_episodes:
            rollout = env.rollout(
                max_policy_steps,
                policy,
                auto_reset=True,
                break_when_any_done=per_call == 1,
                break_when_all_done=per_call > 1,
            )
            episodes += _first_episodes(rollout)[: n_episodes - len(episodes)]
            bar.update(min(per_call, bar.total - bar.n))
    bar.close()
    return episodes


def evaluate(
    env: EnvBase,
    policy: Callable,
    n_episodes: int,
    seed: int,
    max_policy_steps: int,
    success_fn: SuccessFn = default_success,
    progress: bool = False,
) -> dict[str, float]:
    """Run ``n_episodes`` deterministic episodes (the policy's mode), seeded by ``seed``.

    Batched envs (``batch_size [N]``) run ``N`` episodes at a time; each world's first
    episode counts.

    Returns:
        ``success_rate``, ``return_mean``, ``return_std``, ``macro_length_mean``,
        ``episode_env_steps_mean``, ``episodes``.
    """
    stats = [
        episode_stats(ep, success_fn)
        for ep in rollout_episodes(env, policy, n_episodes, seed, max_policy_steps, progress)
    ]
    returns = torch.tensor([s["return"] for s in stats])
    return {
        "success_rate": float(sum(s["success"] for s in stats) / len(stats)),
        "return_mean": float(returns.mean()),
        "return_std": float(returns.std()) if len(stats) > 1 else 0.0,
        "macro_length_mean": float(
            sum(s["env_steps"] for s in stats) / max(1, sum(s["policy_steps"] for s in stats))
        ),
        "episode_env_steps_mean": float(sum(s["env_steps"] for s in stats) / len(stats)),
        "episodes": len(stats),
    }


def plot_learning_curve(
    history: Sequence[dict[str, float]], path: str | Path, title: str = ""
) -> Path | None:
    """Eval success rate and return against primitive env steps, saved as a PNG."""
    rows = [h for h in history if "eval/success_rate" in h]
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [h["env_steps"] for h in rows]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2))
    axes[0].plot(steps, [h["eval/success_rate"] for h in rows], marker="o")
    axes[0].set_ylim(-0.05, 1.05)
    axes[0].set_ylabel("eval success rate")
    axes[1].plot(steps, [h["eval/return_mean"] for h in rows], marker="o", color="C1")
    axes[1].set_ylabel("eval return")
    for ax in axes:
        ax.set_xlabel("env steps (primitive)")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
