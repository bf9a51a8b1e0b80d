"""Environments and scripted experts, behind one name-based entry point.

``make_env(name)`` builds any environment easrl knows by its short name; ``make_expert``
builds the scripted expert that demonstrates it.

Names:
    ``FetchReach``, ``FetchPush``, ``FetchPickAndPlace`` (gymnasium-robotics ``-v4``, MuJoCo),
    ``ContinuousWorld-DownAndUp``, ``ContinuousWorld-DownOnly``,
    ``ContinuousWorld-PushedDownAndUp``, ``ContinuousWorld-PushedDownOnly``,
    ``ContinuousWorld-WallGap`` (the extensive-search variant),
    ``RobotHand`` (a kinematic hand that carries a rod to a basket, the paper's second base
    task, with smooth proportional-control demos; :mod:`easrl.envs.robot_hand`),
    ``PointMaze-Medium``, ``PointMaze-Large`` (gymnasium-robotics ``-v3``, MuJoCo, the D4RL
    maze2d mazes; goal-conditioned, episodes end at the goal; :mod:`easrl.envs.point_maze`).

Goal-conditioned tasks (Fetch and PointMaze: :func:`is_goal_conditioned`) have a per-step
reward of ``(achieved_goal, desired_goal)`` for hindsight relabelling
(:func:`relabel_reward_fn`) and a goal success test (:func:`goal_success_fn`); PointMaze's
episodes end at success (:func:`goal_terminates`), Fetch's never do.

Examples:
    >>> from easrl.envs import make_env
    >>> env = make_env("ContinuousWorld-DownOnly", num_envs=8, seed=0)
    >>> env.batch_size
    torch.Size([8])
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from typing import Any

import torch
from torchrl.envs import EnvBase

from easrl.errors import UnknownEnvError

FETCH_IDS = {
    "FetchReach": "FetchReach-v4",
    "FetchPush": "FetchPush-v4",
    "FetchPickAndPlace": "FetchPickAndPlace-v4",
}
CONTINUOUS_WORLD_VARIANTS = (
    "DownAndUp",
    "DownOnly",
    "PushedDownAndUp",
    "PushedDownOnly",
    "WallGap",
)
ROBOT_HAND = "RobotHand"
POINT_MAZE_NAMES = ("PointMaze-Medium", "PointMaze-Large")
ENV_NAMES = (
    tuple(FETCH_IDS)
    + tuple(f"ContinuousWorld-{v}" for v in CONTINUOUS_WORLD_VARIANTS)
    + (ROBOT_HAND,)
    + POINT_MAZE_NAMES
)

GoalFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]
"""``(achieved_goal [..., G], desired_goal [..., G]) -> [...]`` (a reward or a success flag)."""


EXPERT_REVISIONS: dict[str, int] = {"RobotHand": 2}
"""Environments whose scripted expert changed what it demonstrates, by revision: their
cached demos (:func:`easrl.decoders.build.ensure_demos`) are keyed by it, so demos of an
older expert are collected anew. RobotHand 2: under noise the expert no longer falls back a
phase right after a switch."""


class GoalReward:
    """A goal-conditioned task's relabelling reward, and where its episodes end.

    Calling it is calling ``reward``. ``terminal_success`` is the task's success test when an
    episode ends at success (PointMaze), ``None`` when success ends nothing (Fetch): hindsight
    relabelling (:class:`~easrl.agents.her.HindsightRelabeller`) reads it to make a copy whose
    new goal is reached terminate there.

    Examples:
        >>> import torch
        >>> r = relabel_reward_fn("PointMaze-Medium")
        >>> r(torch.zeros(1, 2), torch.zeros(1, 2)).tolist(), r.terminal_success is not None
        ([1.0], True)
        >>> relabel_reward_fn("FetchReach").terminal_success is None
        True
    """

    def __init__(self, reward: GoalFn, terminal_success: GoalFn | None = None) -> None:
        self.reward = reward
        self.terminal_success = terminal_success

    def __call__(self, achieved: torch.Tensor, desired: torch.Tensor) -> torch.Tensor:
        return self.reward(achieved, desired)

    def __repr__(self) -> str:
        return f"GoalReward({self.reward!r}, terminal_success={self.terminal_success!r})"


def check_env_name(name: str) -> None:
    if name in ENV_NAMES:
        return
    close = difflib.get_close_matches(name, ENV_NAMES, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise UnknownEnvError(
        f"unknown environment {name!r}.{hint} Known environments: {', '.join(ENV_NAMES)}"
    )


def is_fetch(name: str) -> bool:
    """Whether ``name`` is a (goal-conditioned, MuJoCo) Fetch task."""
    check_env_name(name)
    return name in FETCH_IDS


def is_point_maze(name: str) -> bool:
    """Whether ``name`` is a (goal-conditioned, MuJoCo) PointMaze task.

    Examples:
        >>> is_point_maze("PointMaze-Large"), is_point_maze("FetchReach")
        (True, False)
    """
    check_env_name(name)
    return name in POINT_MAZE_NAMES


def is_goal_conditioned(name: str) -> bool:
    """Whether ``name`` is a goal-conditioned task (Fetch, PointMaze): dict observations with
    ``achieved_goal`` / ``desired_goal``, a reward of the two (hindsight relabelling).

    Examples:
        >>> is_goal_conditioned("PointMaze-Medium"), is_goal_conditioned("FetchPush")
        (True, True)
        >>> is_goal_conditioned("ContinuousWorld-DownOnly")
        False
    """
    check_env_name(name)
    return name in FETCH_IDS or name in POINT_MAZE_NAMES


def _check_goal_conditioned(name: str) -> None:
    if not is_goal_conditioned(name):
        goal = [n for n in ENV_NAMES if n in FETCH_IDS or n in POINT_MAZE_NAMES]
        raise ValueError(f"{name} is not a goal-conditioned task; these are: {', '.join(goal)}")


def goal_terminates(name: str) -> bool:
    """Whether a goal-conditioned task's episode ends (``terminated``) when the goal is reached.

    PointMaze: yes (``continuing_task=False``); Fetch: no (its episodes are only truncated).

    Raises:
        ValueError: ``name`` is not goal-conditioned.

    Examples:
        >>> goal_terminates("PointMaze-Medium"), goal_terminates("FetchPickAndPlace")
        (True, False)
    """
    _check_goal_conditioned(name)
    return name in POINT_MAZE_NAMES


def relabel_reward_fn(name: str, sparse: bool = True) -> GoalReward:
    """The per-step reward ``(achieved, desired) -> reward [...]`` of a goal-conditioned task,
    batched in torch, for hindsight relabelling (the env's own ``compute_reward``), as a
    :class:`GoalReward` that also carries the success test of tasks ending at success.

    Fetch: sparse -1 / 0 (5 cm), dense ``-distance``, no termination; PointMaze: sparse
    0 / 1 (0.45 m), dense ``exp(-distance)``, the episode terminates at success.

    Raises:
        ValueError: ``name`` is not goal-conditioned.

    Examples:
        >>> import torch
        >>> reward = relabel_reward_fn("PointMaze-Medium")
        >>> reward(torch.zeros(2, 2), torch.tensor([[0.1, 0.0], [1.0, 0.0]])).tolist()
        [1.0, 0.0]
        >>> relabel_reward_fn("FetchReach")(torch.zeros(1, 3), torch.ones(1, 3)).tolist()
        [-1.0]
    """
    import functools

    _check_goal_conditioned(name)
    reward_type = "sparse" if sparse else "dense"
    if name in FETCH_IDS:
        from easrl.envs.fetch import fetch_compute_reward

        reward = functools.partial(fetch_compute_reward, FETCH_IDS[name], reward_type=reward_type)
        return GoalReward(reward)
    from easrl.envs.point_maze import point_maze_compute_reward

    reward = functools.partial(point_maze_compute_reward, reward_type=reward_type)
    return GoalReward(reward, goal_success_fn(name) if goal_terminates(name) else None)


def goal_success_fn(name: str) -> GoalFn:
    """The success test ``(achieved, desired) -> bool [...]`` of a goal-conditioned task
    (Fetch: within 5 cm; PointMaze: within 0.45 m).

    Raises:
        ValueError: ``name`` is not goal-conditioned.

    Examples:
        >>> import torch
        >>> goal_success_fn("PointMaze-Large")(torch.zeros(2), torch.tensor([0.3, 0.0]))
        tensor(True)
    """
    _check_goal_conditioned(name)
    if name in FETCH_IDS:
        from easrl.envs.fetch import fetch_is_success

        return fetch_is_success
    from easrl.envs.point_maze import point_maze_is_success

    return point_maze_is_success


def goal_value_bounds(
    name: str, gamma: float, sparse: bool = True
) -> tuple[float | None, float | None]:
    """The range of a goal-conditioned task's discounted returns (for clipping TD targets).

    Fetch: sparse ``[-1 / (1 - gamma), 0]``, dense ``(None, 0]``. PointMaze: sparse
    ``[0, 1]``: the reward is 1 only at success and the episode ends there (hindsight copies
    too: :class:`~easrl.agents.her.HindsightRelabeller` terminates a copy at its first
    successful step and counts its reward up to that step), so a return is ``gamma**t`` or
    0; dense (``exp(-distance)`` in ``(0, 1]`` every step): ``[0, 1 / (1 - gamma)]``.

    Examples:
        >>> goal_value_bounds("FetchReach", 0.98)[0] < 0, goal_value_bounds("PointMaze-Medium", 0.5)
        (True, (0.0, 1.0))
        >>> goal_value_bounds("PointMaze-Medium", 0.5, sparse=False)
        (0.0, 2.0)
    """
    _check_goal_conditioned(name)
    if name in FETCH_IDS:
        return (-1.0 / (1.0 - float(gamma)), 0.0) if sparse else (None, 0.0)
    return (0.0, 1.0) if sparse else (0.0, 1.0 / (1.0 - float(gamma)))


def make_env(
    name: str,
    num_envs: int = 1,
    seed: int | None = None,
    device: str = "cpu",
    max_episode_steps: int | None = None,
    sparse: bool | None = None,
    parallel: bool = False,
    **kwargs: Any,
) -> EnvBase:
    """Build an environment by name.

    Args:
        name: one of :data:`ENV_NAMES`.
        num_envs: number of worlds. ContinuousWorld and RobotHand batch them natively
            (``batch_size=[num_envs]``); Fetch and PointMaze use one ``GymWrapper`` for 1, else a
            ``SerialEnv`` (or ``ParallelEnv`` with ``parallel=True``).
        seed: seeds the env (identical seeds give identical rollouts).
        device: the env's device.
        max_episode_steps: episode limit (truncation); ``None`` keeps the task default
            (ContinuousWorld 400, Fetch 50, RobotHand 500, PointMaze-Medium 600,
            PointMaze-Large 800).
        sparse: ContinuousWorld: drop the per-step ``-|p - g|`` term; RobotHand: drop the
            per-step ``-(remaining path)`` term; Fetch, PointMaze: sparse (``True``, the
            default) or dense reward.
        **kwargs: passed to the underlying builder.

    Examples:
        >>> env = make_env("ContinuousWorld-DownOnly", num_envs=2, seed=0)
        >>> env.batch_size, env.action_spec.shape
        (torch.Size([2]), torch.Size([2, 2]))
        >>> env.rollout(3)["next", "reward"].shape
        torch.Size([2, 3, 1])
    """
    check_env_name(name)
    if name in FETCH_IDS:
        from easrl.envs.fetch import make_fetch_env

        if kwargs.pop("time_penalty", 0.0):
            raise ValueError(
                f"time_penalty is a ContinuousWorld setting; {name} has its own reward "
                "(sparse -1/0 or dense); set env.time_penalty=0"
            )

        return make_fetch_env(
            FETCH_IDS[name],
            num_envs=num_envs,
            seed=seed,
            device=device,
            max_episode_steps=max_episode_steps,
            reward_type="dense" if sparse is False else "sparse",
            parallel=parallel,
            **kwargs,
        )
    if name in POINT_MAZE_NAMES:
        from easrl.envs.point_maze import make_point_maze_env

        if kwargs.pop("time_penalty", 0.0):
            raise ValueError(
                f"time_penalty is a ContinuousWorld setting; {name} has its own reward "
                "(sparse 0/1 or dense); set env.time_penalty=0"
            )
        return make_point_maze_env(
            name,
            num_envs=num_envs,
            seed=seed,
            device=device,
            max_episode_steps=max_episode_steps,
            reward_type="dense" if sparse is False else "sparse",
            parallel=parallel,
            **kwargs,
        )
    if name == ROBOT_HAND:
        from easrl.envs.robot_hand import RobotHandEnv

        env = RobotHandEnv(
            batch_size=[num_envs],
            max_episode_steps=500 if max_episode_steps is None else max_episode_steps,
            sparse=bool(sparse),
            device=device,
            **kwargs,
        )
        if seed is not None:
            env.set_seed(seed)
        return env
    from easrl.envs.continuous_world import ContinuousWorldEnv

    variant = name.split("-", 1)[1]
    env = ContinuousWorldEnv(
        variant=variant,
        batch_size=[num_envs],
        max_episode_steps=400 if max_episode_steps is None else max_episode_steps,
        sparse=bool(sparse),
        device=device,
        **kwargs,
    )
    if seed is not None:
        env.set_seed(seed)
    return env


def make_expert(name: str, env: EnvBase | None = None, **kwargs: Any):
    """Build the scripted expert policy for environment ``name``.

    The expert is a TensorDict-in/TensorDict-out module: it reads the observation keys
    and writes ``"action"`` and ``"expert_phase"`` (int64, the ground truth that
    segmentation is scored against). It runs through ``env.rollout`` and collectors.

    Examples:
        >>> env = make_env("ContinuousWorld-DownOnly", num_envs=2, seed=0)
        >>> expert = make_expert("ContinuousWorld-DownOnly", env=env)
        >>> demo = env.rollout(5, expert)
        >>> demo["action"].shape, demo["expert_phase"].dtype
        (torch.Size([2, 5, 2]), torch.int64)
    """
    check_env_name(name)
    if name in FETCH_IDS:
        from easrl.envs.fetch_experts import make_fetch_expert

        return make_fetch_expert(FETCH_IDS[name], env=env, **kwargs)
    if name in POINT_MAZE_NAMES:
        from easrl.envs.maze_experts import make_point_maze_expert

        return make_point_maze_expert(name, env=env, **kwargs)
    if name == ROBOT_HAND:
        from easrl.envs.hand_experts import make_robot_hand_expert

        return make_robot_hand_expert(env=env, **kwargs)
    from easrl.envs.cw_experts import make_continuous_world_expert

    return make_continuous_world_expert(name.split("-", 1)[1], env=env, **kwargs)
