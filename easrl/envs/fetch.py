"""Builders for the gymnasium-robotics Fetch tasks as TorchRL environments.

:func:`make_fetch_env` returns a TorchRL :class:`~torchrl.envs.GymWrapper` around a
gymnasium ``-v4`` Fetch env (MuJoCo bindings) whose dict observation is cast to
``float32`` by a tiny gymnasium wrapper (:class:`Float32Observation`), so no
``DoubleToFloat`` transform is needed and the env stays a *bare* ``GymWrapper``
(the latent-action transform's fast path calls the raw gymnasium env inside it).
Several copies are batched in a :class:`~torchrl.envs.SerialEnv` (or
:class:`~torchrl.envs.ParallelEnv`).

Keys: ``"observation"`` (Reach: 10, Push / PickAndPlace: 25 floats), ``"achieved_goal"``
[3], ``"desired_goal"`` [3]; ``"action"`` [4] in [-1, 1] = ``(dx, dy, dz, gripper)``;
``"reward"`` [1] (sparse: -1 / 0, dense: ``-|achieved - desired|``); the tasks never
terminate, episodes are truncated at ``max_episode_steps`` (default 50).

The observation vector (gymnasium-robotics ``BaseFetchEnv._get_obs``) holds, in order:
``grip_pos`` [3], ``object_pos`` [3], ``object_rel_pos`` [3] (object - grip),
``gripper_state`` [2] (finger joints), ``object_rot`` [3], ``object_velp`` [3],
``object_velr`` [3], ``grip_velp`` [3], ``gripper_vel`` [2]; Reach has no object terms.
See :data:`OBS_LAYOUT`.

:func:`fetch_compute_reward` and :func:`fetch_is_success` are torch, batched copies of
the envs' ``compute_reward`` / ``_is_success`` for hindsight goal relabelling.

Headless machines: construction never touches OpenGL. Importing this module sets
``MUJOCO_GL=egl`` unless already set, so ``make_fetch_env(..., render_mode="rgb_array")``
followed by ``env._env.render()`` returns an RGB frame without a display (EGL works on the
project's machines; OSMesa is not installed).

Examples:
    >>> from easrl.envs.fetch import make_fetch_env
    >>> env = make_fetch_env("FetchReach-v4", seed=0)
    >>> td = env.rollout(3)
    >>> td["next", "observation"].shape, td["next", "observation"].dtype
    (torch.Size([3, 10]), torch.float32)
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import io
import os
import sys
from collections.abc import Callable
from typing import Any

# Fetch needs no rendering; a headless machine must never break construction.
os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402


def _import_gymnasium_robotics() -> Any:
    """``import gymnasium_robotics`` without the notice it prints to stderr on import.

    gymnasium-robotics 1.4 prints a notice about the Adroit hand envs' rewards on every
    import; easrl uses no Adroit env, and the line would stand before every easrl error
    message. Anything else written to stderr during the import is passed on.
    """
    captured = io.StringIO()
    with contextlib.redirect_stderr(captured):
        import gymnasium_robotics
    text = "".join(
        line
        for line in captured.getvalue().splitlines(keepends=True)
        if not ("AdroitHand" in line and "reward functions were updated" in line)
    )
    if text:
        sys.stderr.write(text)
    return gymnasium_robotics


gymnasium_robotics = _import_gymnasium_robotics()
import numpy as np  # noqa: E402
import torch  # noqa: E402
from torchrl.envs import EnvBase, GymWrapper, ParallelEnv, SerialEnv  # noqa: E402

from easrl.errors import UnknownEnvError  # noqa: E402

FETCH_ENV_IDS: tuple[str, ...] = ("FetchReach-v4", "FetchPush-v4", "FetchPickAndPlace-v4")
"""The gymnasium-robotics ids :func:`make_fetch_env` builds."""

DISTANCE_THRESHOLD = 0.05
"""Success radius (metres) of every Fetch task (``distance_threshold`` in gymnasium-robotics)."""

DEFAULT_MAX_EPISODE_STEPS = 50
"""gymnasium-robotics' registered time limit of the Fetch tasks."""

_OBJECT_LAYOUT = {
    "grip_pos": slice(0, 3),
    "object_pos": slice(3, 6),
    "object_rel_pos": slice(6, 9),
    "gripper_state": slice(9, 11),
    "object_rot": slice(11, 14),
    "object_velp": slice(14, 17),
    "object_velr": slice(17, 20),
    "grip_velp": slice(20, 23),
    "gripper_vel": slice(23, 25),
}
OBS_LAYOUT: dict[str, dict[str, slice]] = {
    "FetchReach-v4": {
        "grip_pos": slice(0, 3),
        "gripper_state": slice(3, 5),
        "grip_velp": slice(5, 8),
        "gripper_vel": slice(8, 10),
    },
    "FetchPush-v4": _OBJECT_LAYOUT,
    "FetchPickAndPlace-v4": _OBJECT_LAYOUT,
}
"""Where each named quantity lives in the ``"observation"`` vector, per task."""


def canonical_fetch_id(env_id: str) -> str:
    """Return the gymnasium id for ``env_id`` (``"FetchReach"`` or ``"FetchReach-v4"``).

    Raises:
        UnknownEnvError: ``env_id`` is not a supported Fetch task.

    Examples:
        >>> canonical_fetch_id("FetchPush")
        'FetchPush-v4'
    """
    if env_id in FETCH_ENV_IDS:
        return env_id
    if f"{env_id}-v4" in FETCH_ENV_IDS:
        return f"{env_id}-v4"
    close = difflib.get_close_matches(env_id, FETCH_ENV_IDS, n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    raise UnknownEnvError(
        f"unknown Fetch env id {env_id!r}.{hint} Supported: {', '.join(FETCH_ENV_IDS)} "
        "(gymnasium-robotics 1.4.2, MuJoCo bindings)."
    )


def _gym() -> Any:
    """Return ``gymnasium`` with the robotics envs registered."""
    gym.register_envs(gymnasium_robotics)
    return gym


class Float32Observation(gym.ObservationWrapper):
    """A gymnasium wrapper casting every entry of a (dict or box) observation to ``float32``.

    Examples:
        >>> import gymnasium as gym
        >>> from easrl.envs.fetch import Float32Observation, _gym
        >>> env = Float32Observation(_gym().make("FetchReach-v4"))
        >>> obs, _ = env.reset(seed=0)
        >>> obs["observation"].dtype
        dtype('float32')
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observation_space = _float32_space(env.observation_space)

    def observation(self, observation: Any) -> Any:
        if isinstance(observation, dict):
            return {k: np.asarray(v, dtype=np.float32) for k, v in observation.items()}
        return np.asarray(observation, dtype=np.float32)


def _float32_space(space: gym.Space) -> gym.Space:
    if isinstance(space, gym.spaces.Dict):
        return gym.spaces.Dict({k: _float32_space(s) for k, s in space.spaces.items()})
    if isinstance(space, gym.spaces.Box):
        return gym.spaces.Box(
            low=space.low.astype(np.float32),
            high=space.high.astype(np.float32),
            shape=space.shape,
            dtype=np.float32,
        )
    return space


def _make_single(
    env_id: str,
    max_episode_steps: int,
    reward_type: str,
    device: str | torch.device,
    gym_kwargs: dict[str, Any],
) -> GymWrapper:
    gym = _gym()
    raw = gym.make(
        env_id, max_episode_steps=max_episode_steps, reward_type=reward_type, **gym_kwargs
    )
    return GymWrapper(Float32Observation(raw), device=device)


def make_fetch_env(
    env_id: str,
    num_envs: int = 1,
    seed: int | None = None,
    device: str | torch.device = "cpu",
    max_episode_steps: int | None = None,
    reward_type: str = "sparse",
    parallel: bool = False,
    **kwargs: Any,
) -> EnvBase:
    """Build a Fetch task as a TorchRL env.

    Args:
        env_id: ``"FetchReach-v4"``, ``"FetchPush-v4"`` or ``"FetchPickAndPlace-v4"``
            (the ``-v4`` suffix may be left out).
        num_envs: 1 gives a bare ``GymWrapper`` (batch size ``[]``); more give a
            ``SerialEnv`` (``ParallelEnv`` with ``parallel=True``) of that many, batch
            size ``[num_envs]``.
        seed: seeds the env (worker ``i`` of a batch gets ``seed + i``); identical seeds
            give identical rollouts.
        device: the TorchRL env's device.
        max_episode_steps: time limit (truncation); ``None`` keeps 50.
        reward_type: ``"sparse"`` (-1 until within 5 cm of the goal, then 0) or ``"dense"``
            (minus the distance).
        parallel: use worker processes instead of one process.
        **kwargs: passed to ``gymnasium.make`` (e.g. ``render_mode="rgb_array"``).

    Raises:
        UnknownEnvError: ``env_id`` is not a supported Fetch task.
        ValueError: bad ``num_envs``, ``reward_type`` or ``max_episode_steps``.

    Examples:
        >>> env = make_fetch_env("FetchPickAndPlace", num_envs=2, seed=1)
        >>> env.batch_size, env.action_spec.shape
        (torch.Size([2]), torch.Size([2, 4]))
        >>> env.close()
    """
    env_id = canonical_fetch_id(env_id)
    if max_episode_steps is None:
        max_episode_steps = DEFAULT_MAX_EPISODE_STEPS
    check_gym_env_args(num_envs, reward_type, max_episode_steps)
    make: Callable[[], GymWrapper] = functools.partial(
        _make_single, env_id, int(max_episode_steps), reward_type, device, dict(kwargs)
    )
    return batch_gym_envs(make, num_envs, parallel, device, seed)


def check_gym_env_args(num_envs: int, reward_type: str, max_episode_steps: int) -> None:
    """The arguments every gymnasium-robotics task builder takes, checked (``ValueError``)."""
    if reward_type not in ("sparse", "dense"):
        raise ValueError(f"reward_type must be 'sparse' or 'dense', got {reward_type!r}")
    if int(num_envs) < 1:
        raise ValueError(f"num_envs must be >= 1, got {num_envs}")
    if int(max_episode_steps) < 1:
        raise ValueError(f"max_episode_steps must be >= 1 or None, got {max_episode_steps}")


def batch_gym_envs(
    make: Callable[[], GymWrapper],
    num_envs: int,
    parallel: bool,
    device: str | torch.device,
    seed: int | None,
) -> EnvBase:
    """``make()`` for one world, else a ``SerialEnv`` (``ParallelEnv`` with ``parallel``) of
    ``num_envs`` of them, seeded with ``seed`` (world ``i``: ``seed + i``) unless ``None``.

    Examples:
        >>> make = functools.partial(_make_single, "FetchReach-v4", 50, "sparse", "cpu", {})
        >>> batch_gym_envs(make, 2, False, "cpu", seed=0).batch_size
        torch.Size([2])
    """
    if num_envs == 1:
        env: EnvBase = make()
    elif parallel:
        env = ParallelEnv(int(num_envs), make, device=device)
    else:
        env = SerialEnv(int(num_envs), make, device=device)
    if seed is not None:
        env.set_seed(int(seed))
    return env


def fetch_compute_reward(
    env_id: str,
    achieved_goal: torch.Tensor,
    desired_goal: torch.Tensor,
    reward_type: str = "sparse",
    keepdim: bool = False,
) -> torch.Tensor:
    """The Fetch reward of ``achieved_goal`` for ``desired_goal``, batched, in torch.

    Equals ``env.unwrapped.compute_reward(achieved, desired, info)`` of the gymnasium env
    (all Fetch tasks share it, with a 5 cm threshold), so transitions can be relabelled
    with new goals (hindsight experience replay).

    Args:
        env_id: the task (validated; all tasks share one reward function).
        achieved_goal: ``[..., 3]``.
        desired_goal: ``[..., 3]`` (broadcast against ``achieved_goal``).
        reward_type: ``"sparse"`` (``-1.0`` if farther than 5 cm, else ``0.0``) or
            ``"dense"`` (minus the distance).
        keepdim: return ``[..., 1]`` (the shape of a TorchRL ``"reward"`` entry) instead
            of ``[...]``.

    Examples:
        >>> import torch
        >>> a = torch.tensor([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
        >>> fetch_compute_reward("FetchPush-v4", a, torch.zeros(3)).tolist()
        [-0.0, -1.0]
    """
    canonical_fetch_id(env_id)
    d = torch.linalg.vector_norm(achieved_goal - desired_goal, dim=-1)
    if reward_type == "sparse":
        r = -(d > DISTANCE_THRESHOLD).to(torch.float32)
    elif reward_type == "dense":
        r = -d
    else:
        raise ValueError(f"reward_type must be 'sparse' or 'dense', got {reward_type!r}")
    return r.unsqueeze(-1) if keepdim else r


def fetch_is_success(achieved_goal: torch.Tensor, desired_goal: torch.Tensor) -> torch.Tensor:
    """Whether ``achieved_goal`` lies within 5 cm of ``desired_goal`` (bool ``[...]``).

    Matches the envs' ``info["is_success"]``.

    Examples:
        >>> import torch
        >>> fetch_is_success(torch.zeros(2, 3), torch.tensor([0.01, 0.0, 0.0]))
        tensor([True, True])
    """
    d = torch.linalg.vector_norm(achieved_goal - desired_goal, dim=-1)
    return d < DISTANCE_THRESHOLD
