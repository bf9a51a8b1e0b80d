"""Builders for the gymnasium-robotics PointMaze tasks as TorchRL environments.

:func:`make_point_maze_env` returns a bare TorchRL :class:`~torchrl.envs.GymWrapper`
around ``PointMaze_Medium-v3`` / ``PointMaze_Large-v3`` (MuJoCo; the D4RL ``maze2d`` mazes)
whose dict observation is cast to ``float32`` (:class:`~easrl.envs.fetch.Float32Observation`),
as the Fetch builders do, so the latent-action transform's raw-gymnasium path applies.
Several copies are batched in a :class:`~torchrl.envs.SerialEnv` (or
:class:`~torchrl.envs.ParallelEnv`).

Keys: ``"observation"`` [4] = ``(x, y, vx, vy)`` of the ball, ``"achieved_goal"`` [2]
(the ball's ``x, y``), ``"desired_goal"`` [2]; ``"action"`` [2] in [-1, 1] (a force on the
ball); ``"reward"`` [1]: sparse ``1.0`` within :data:`SUCCESS_RADIUS` (0.45 m) of the goal,
else ``0.0`` (dense: ``exp(-distance)``).

Episodes: ``continuing_task=False`` (the default here; gymnasium-robotics' own default is
``True``), so an episode **terminates at success** (the ball within 0.45 m of the goal)
and is otherwise **truncated** at ``max_episode_steps`` (600 Medium, 800 Large: the
registered limits, D4RL's). Every reset draws a random goal cell and a random, different
start cell (both with ±0.25 m uniform noise): random start/goal pairs, the D4RL way.

:func:`point_maze_compute_reward` and :func:`point_maze_is_success` are batched torch
copies of the env's ``compute_reward`` / ``info["success"]`` for hindsight relabelling.

Examples:
    >>> from easrl.envs.point_maze import make_point_maze_env
    >>> env = make_point_maze_env("PointMaze-Medium", seed=0)
    >>> td = env.rollout(3)
    >>> td["next", "observation"].shape, td["next", "desired_goal"].dtype
    (torch.Size([3, 4]), torch.float32)
"""

from __future__ import annotations

import difflib
import functools
from collections.abc import Callable
from typing import Any

import torch
from torchrl.envs import EnvBase, GymWrapper

from easrl.envs.fetch import Float32Observation, _gym, batch_gym_envs, check_gym_env_args
from easrl.errors import UnknownEnvError

POINT_MAZE_IDS: dict[str, str] = {
    "PointMaze-Medium": "PointMaze_Medium-v3",
    "PointMaze-Large": "PointMaze_Large-v3",
}
"""easrl name -> gymnasium-robotics id."""

DEFAULT_MAX_EPISODE_STEPS: dict[str, int] = {"PointMaze-Medium": 600, "PointMaze-Large": 800}
"""The registered time limits (D4RL's ``maze2d-medium`` / ``maze2d-large``)."""

SUCCESS_RADIUS = 0.45
"""The ball reaches the goal within this distance (m); gymnasium-robotics tests ``<=``."""


def canonical_point_maze_name(name: str) -> str:
    """Return the easrl name of a PointMaze task (``"PointMaze-Medium"`` or its gym id).

    Raises:
        UnknownEnvError: ``name`` is not a supported PointMaze task.

    Examples:
        >>> canonical_point_maze_name("PointMaze_Large-v3")
        'PointMaze-Large'
    """
    if name in POINT_MAZE_IDS:
        return name
    for short, gym_id in POINT_MAZE_IDS.items():
        if name == gym_id:
            return short
    known = tuple(POINT_MAZE_IDS) + tuple(POINT_MAZE_IDS.values())
    close = difflib.get_close_matches(name, known, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise UnknownEnvError(
        f"unknown PointMaze task {name!r}.{hint} Supported: {', '.join(POINT_MAZE_IDS)}"
    )


def _make_single(
    gym_id: str,
    max_episode_steps: int,
    reward_type: str,
    continuing_task: bool,
    device: str | torch.device,
    gym_kwargs: dict[str, Any],
) -> GymWrapper:
    raw = _gym().make(
        gym_id,
        max_episode_steps=max_episode_steps,
        reward_type=reward_type,
        continuing_task=continuing_task,
        **gym_kwargs,
    )
    return GymWrapper(Float32Observation(raw), device=device)


def make_point_maze_env(
    name: str,
    num_envs: int = 1,
    seed: int | None = None,
    device: str | torch.device = "cpu",
    max_episode_steps: int | None = None,
    reward_type: str = "sparse",
    parallel: bool = False,
    continuing_task: bool = False,
    **kwargs: Any,
) -> EnvBase:
    """Build a PointMaze task as a TorchRL env.

    Args:
        name: ``"PointMaze-Medium"`` or ``"PointMaze-Large"`` (or the gym id).
        num_envs: 1 gives a bare ``GymWrapper`` (batch size ``[]``); more give a
            ``SerialEnv`` (``ParallelEnv`` with ``parallel=True``), batch ``[num_envs]``.
        seed: seeds the env (worker ``i`` of a batch gets ``seed + i``).
        device: the TorchRL env's device.
        max_episode_steps: time limit (truncation); ``None``: 600 (Medium) / 800 (Large).
        reward_type: ``"sparse"`` (1 within 0.45 m of the goal, else 0) or ``"dense"``
            (``exp(-distance)``).
        parallel: use worker processes instead of one process.
        continuing_task: ``False`` (default): the episode terminates at success;
            ``True``: gymnasium-robotics' continuing task (no termination, the goal stays;
            truncated at the limit).
        **kwargs: passed to ``gymnasium.make`` (e.g. ``render_mode="rgb_array"``).

    Raises:
        UnknownEnvError: unknown task. ValueError: bad ``num_envs``, ``reward_type`` or
        ``max_episode_steps``.

    Examples:
        >>> env = make_point_maze_env("PointMaze-Large", num_envs=2, seed=1)
        >>> env.batch_size, env.action_spec.shape
        (torch.Size([2]), torch.Size([2, 2]))
        >>> env.close()
    """
    name = canonical_point_maze_name(name)
    if max_episode_steps is None:
        max_episode_steps = DEFAULT_MAX_EPISODE_STEPS[name]
    check_gym_env_args(num_envs, reward_type, max_episode_steps)
    make: Callable[[], GymWrapper] = functools.partial(
        _make_single,
        POINT_MAZE_IDS[name],
        int(max_episode_steps),
        reward_type,
        bool(continuing_task),
        device,
        dict(kwargs),
    )
    return batch_gym_envs(make, num_envs, parallel, device, seed)


def point_maze_compute_reward(
    achieved_goal: torch.Tensor,
    desired_goal: torch.Tensor,
    reward_type: str = "sparse",
    keepdim: bool = False,
) -> torch.Tensor:
    """The PointMaze reward of ``achieved_goal`` for ``desired_goal``, batched, in torch.

    Equals ``env.unwrapped.compute_reward(achieved, desired, info)`` of the gymnasium env
    (Medium and Large share it), for hindsight goal relabelling.

    Args:
        achieved_goal: ``[..., 2]``.
        desired_goal: ``[..., 2]`` (broadcast against ``achieved_goal``).
        reward_type: ``"sparse"`` (``1.0`` within 0.45 m, else ``0.0``) or ``"dense"``
            (``exp(-distance)``).
        keepdim: return ``[..., 1]`` (a TorchRL ``"reward"`` entry) instead of ``[...]``.

    Examples:
        >>> import torch
        >>> a = torch.tensor([[0.0, 0.0], [0.5, 0.0]])
        >>> point_maze_compute_reward(a, torch.zeros(2)).tolist()
        [1.0, 0.0]
    """
    d = torch.linalg.vector_norm(achieved_goal - desired_goal, dim=-1)
    if reward_type == "sparse":
        r = (d <= SUCCESS_RADIUS).to(torch.float32)
    elif reward_type == "dense":
        r = torch.exp(-d)
    else:
        raise ValueError(f"reward_type must be 'sparse' or 'dense', got {reward_type!r}")
    return r.unsqueeze(-1) if keepdim else r


def point_maze_is_success(achieved_goal: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
    """Whether ``achieved_goal`` lies within 0.45 m of ``desired_goal`` (bool ``[...]``).

    Matches the env's ``info["success"]`` (and its termination with ``continuing_task=False``).

    Examples:
        >>> import torch
        >>> point_maze_is_success(torch.zeros(2, 2), torch.tensor([0.4, 0.0]))
        tensor([True, True])
    """
    d = torch.linalg.vector_norm(achieved_goal - desired_goal, dim=-1)
    return d <= SUCCESS_RADIUS
