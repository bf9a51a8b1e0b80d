"""Scripted experts for the Fetch tasks (the base-task demonstrators).

Each expert is a :class:`~tensordict.nn.TensorDictModuleBase`: it reads ``"observation"``
and ``"desired_goal"`` and writes ``"action"`` (``[..., 4]`` float32 in [-1, 1]:
``dx, dy, dz, gripper``) and ``"expert_phase"`` (int64, the batch shape: the index of the
current phase in :attr:`~FetchExpert.phase_names`). Any batch shape works (a bare
``GymWrapper``, a ``SerialEnv``, a collector's batch).

The experts are *stateless*: the phase is a function of the current observation only,
so they behave the same under ``env.rollout``, collectors and partial resets. Within a
phase the motion is saturated proportional control (gain :data:`GAIN`, i.e. full speed
until ~3 cm from the target), so actions are nearly constant inside a phase and change
sharply at phase switches, which is what the segmentation stage looks for.

Phases:
    * ``FetchPickAndPlace-v4``: approach (above the object, gripper open), descend,
      grasp (close), lift, carry (to the goal, holding), release (open, when the object
      lies at a goal on the table), hold (keeping it at a goal in the air).
    * ``FetchPush-v4``: approach (above a point behind the object, away from the goal),
      descend, push (towards the goal), hold (still, once the block is within 2 cm).
    * ``FetchReach-v4``: reach, hold (within 2 cm of the goal).

Examples:
    >>> from easrl.envs.fetch import make_fetch_env
    >>> from easrl.envs.fetch_experts import make_fetch_expert
    >>> env = make_fetch_env("FetchPickAndPlace-v4", seed=0)
    >>> expert = make_fetch_expert("FetchPickAndPlace-v4", env=env)
    >>> td = env.rollout(50, policy=expert)
    >>> bool(td["next", "reward"][-1] == 0)  # the object ends at the goal
    True
    >>> [expert.phase_names[i] for i in td["expert_phase"].unique_consecutive().tolist()]
    ['approach', 'descend', 'grasp', 'lift', 'carry', 'hold']
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase

from easrl.envs.fetch import OBS_LAYOUT, canonical_fetch_id
from easrl.envs.noise import SeededGaussianNoise
from easrl.errors import SpecMismatchError

GAIN = 30.0
"""Proportional gain: action = clip(GAIN * error_in_metres, -1, 1)."""

TABLE_Z = 0.42470
"""Height (m) of the object's centre when it rests on the table (PickAndPlace / Push)."""


def _sat(err: torch.Tensor, gain: float = GAIN) -> torch.Tensor:
    return (gain * err).clamp(-1.0, 1.0)


def _select(
    masks_actions: list[tuple[torch.Tensor, torch.Tensor, int]],
    default_action: torch.Tensor,
    default_phase: int,
) -> tuple[torch.Tensor, torch.Tensor]:
    """First-match-wins selection of (action, phase) from ``(mask, action, phase)`` triples."""
    action = default_action
    phase = torch.full(
        default_action.shape[:-1], default_phase, dtype=torch.int64, device=default_action.device
    )
    for mask, act, ph in reversed(masks_actions):
        action = torch.where(mask.unsqueeze(-1), act, action)
        phase = torch.where(mask, torch.full_like(phase, ph), phase)
    return action, phase


def _cat(xyz: torch.Tensor, grip: float | torch.Tensor) -> torch.Tensor:
    if not isinstance(grip, torch.Tensor):
        grip = torch.full(xyz.shape[:-1] + (1,), float(grip), dtype=xyz.dtype, device=xyz.device)
    return torch.cat([xyz, grip], dim=-1)


class FetchExpert(TensorDictModuleBase):
    """Base class of the scripted Fetch experts (stateless, batched, optional noise).

    Args:
        env_id: the task it demonstrates.
        noise: standard deviation of Gaussian noise added to the ``dx, dy, dz`` channels
            (before clipping to [-1, 1]); 0 gives deterministic, sharp actions.
        seed: seeds the noise generator (identical seeds give identical noise).

    Subclasses implement :meth:`act`.

    Examples:
        >>> expert = make_fetch_expert("FetchReach-v4")
        >>> expert.phase_names, expert.in_keys, expert.out_keys
        (['reach', 'hold'], ['observation', 'desired_goal'], ['action', 'expert_phase'])
    """

    phase_names: list[str] = []

    def __init__(self, env_id: str, noise: float = 0.0, seed: int | None = None) -> None:
        super().__init__()
        self.env_id = canonical_fetch_id(env_id)
        if noise < 0:
            raise ValueError(f"noise must be >= 0 (a standard deviation), got {noise}")
        self.noise = float(noise)
        self.seed = seed
        self.layout = OBS_LAYOUT[self.env_id]
        self.in_keys = ["observation", "desired_goal"]
        self.out_keys = ["action", "expert_phase"]
        self._noise = SeededGaussianNoise(self.noise, seed)

    def part(self, obs: torch.Tensor, name: str) -> torch.Tensor:
        """The named slice of the observation (see :data:`easrl.envs.fetch.OBS_LAYOUT`)."""
        return obs[..., self.layout[name]]

    def act(self, obs: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Return ``(action [..., 4], phase [...])`` for observations ``[..., D]``."""
        raise NotImplementedError

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get("observation")
        goal = tensordict.get("desired_goal")
        if obs is None or goal is None:
            raise KeyError(
                f"{type(self).__name__} needs 'observation' and 'desired_goal' in the "
                f"tensordict, got keys {list(tensordict.keys())}; pass the Fetch env's "
                "observations (make_fetch_env)"
            )
        obs = obs.to(torch.float32)
        goal = goal.to(torch.float32)
        action, phase = self.act(obs, goal)
        if self.noise > 0:
            action = action.clone()
            action[..., :3] = action[..., :3] + self._noise(action[..., :3])
        tensordict.set("action", action.clamp(-1.0, 1.0).to(torch.float32))
        tensordict.set("expert_phase", phase)
        return tensordict


class FetchReachExpert(FetchExpert):
    """Move the gripper straight to the goal (saturated), then hold it there.

    Examples:
        >>> from easrl.envs.fetch import make_fetch_env, fetch_is_success
        >>> env = make_fetch_env("FetchReach-v4", seed=3)
        >>> td = env.rollout(50, policy=FetchReachExpert())
        >>> bool(fetch_is_success(td["next", "achieved_goal"][-1], td["next", "desired_goal"][-1]))
        True
    """

    phase_names = ["reach", "hold"]

    def __init__(
        self,
        env_id: str = "FetchReach-v4",
        noise: float = 0.0,
        seed: int | None = None,
        hold_radius: float = 0.02,
    ) -> None:
        super().__init__(env_id, noise, seed)
        self.hold_radius = float(hold_radius)

    def act(self, obs: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        grip = self.part(obs, "grip_pos")
        err = goal - grip
        action = _cat(_sat(err), 0.0)
        hold = torch.linalg.vector_norm(err, dim=-1) < self.hold_radius
        phase = hold.to(torch.int64)
        return action, phase


class FetchPushExpert(FetchExpert):
    """Go behind the object (on the far side from the goal), lower, push it to the goal.

    Args:
        behind: distance (m) behind the object's centre where pushing starts.
        hover: height (m) above the object at which the gripper travels.
        push_gain: pushing speed = clip(push_gain * (distance to goal - stop_radius), 0, 1)
            (the block slides on after contact, so the push slows down near the goal).
        stop_radius: distance (m) to the goal at which pushing stops.
        hold_radius: once the block is this close to the goal the expert stays still.

    Examples:
        >>> expert = FetchPushExpert()
        >>> expert.phase_names
        ['approach', 'descend', 'push', 'hold']
    """

    phase_names = ["approach", "descend", "push", "hold"]

    def __init__(
        self,
        env_id: str = "FetchPush-v4",
        noise: float = 0.0,
        seed: int | None = None,
        behind: float = 0.06,
        hover: float = 0.05,
        push_gain: float = 8.0,
        stop_radius: float = 0.01,
        hold_radius: float = 0.02,
    ) -> None:
        super().__init__(env_id, noise, seed)
        self.behind = float(behind)
        self.hover = float(hover)
        self.push_gain = float(push_gain)
        self.stop_radius = float(stop_radius)
        self.hold_radius = float(hold_radius)

    def act(self, obs: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        grip = self.part(obs, "grip_pos")
        obj = self.part(obs, "object_pos")
        to_goal = goal[..., :2] - obj[..., :2]
        dist_goal = torch.linalg.vector_norm(to_goal, dim=-1, keepdim=True)
        direction = to_goal / dist_goal.clamp_min(1e-6)
        d = grip[..., :2] - obj[..., :2]
        along = (d * direction).sum(-1)
        lateral_vec = d - along.unsqueeze(-1) * direction
        lateral = torch.linalg.vector_norm(lateral_vec, dim=-1)
        height = grip[..., 2] - obj[..., 2]
        start_xy = obj[..., :2] - self.behind * direction

        behind_ok = (along < -0.025) & (along > -self.behind - 0.03)
        low = height < 0.015
        push = behind_ok & (lateral < 0.02) & low
        descend = (~push) & (torch.linalg.vector_norm(grip[..., :2] - start_xy, dim=-1) < 0.015)

        # push: move along the line object -> goal, slowing down near the goal (the block
        # slides on after contact), correcting sideways drift
        speed = (self.push_gain * (dist_goal - self.stop_radius)).clamp(0.0, 1.0)
        push_xy = (direction * speed - _sat(lateral_vec, GAIN / 2)).clamp(-1.0, 1.0)
        push_z = _sat(obj[..., 2:3] - grip[..., 2:3])
        a_push = _cat(torch.cat([push_xy, push_z], -1), -1.0)
        # descend onto the start point, at the object's height
        a_desc = _cat(
            torch.cat([_sat(start_xy - grip[..., :2]), _sat(obj[..., 2:3] - grip[..., 2:3])], -1),
            -1.0,
        )
        # approach: travel above the start point; rise first when low next to the object
        near_low = (height < self.hover - 0.01) & (torch.linalg.vector_norm(d, dim=-1) < 0.1)
        app_xy = torch.where(
            near_low.unsqueeze(-1), torch.zeros_like(start_xy), _sat(start_xy - grip[..., :2])
        )
        app_z = _sat(obj[..., 2:3] + self.hover - grip[..., 2:3])
        a_app = _cat(torch.cat([app_xy, app_z], -1), -1.0)
        hold = dist_goal.squeeze(-1) < self.hold_radius
        a_hold = _cat(torch.zeros_like(grip), -1.0)
        return _select([(hold, a_hold, 3), (push, a_push, 2), (descend, a_desc, 1)], a_app, 0)


class FetchPickAndPlaceExpert(FetchExpert):
    """Pick the object up and carry it to the goal (the base-task demonstrator).

    Phases: approach (above the object, gripper open), descend, grasp (close the
    gripper), lift, carry (to the goal, holding), release (open, once the object lies at
    a goal on the table), hold (keep the object at a goal in the air until the episode ends).

    Args:
        hover: height (m) above the object from which the gripper descends.
        lift: height (m) above the table the object is lifted to before it is carried.
        hold_radius: an in-the-air goal is held (fine proportional control, no longer
            saturated) once the object is this close.

    Examples:
        >>> FetchPickAndPlaceExpert().phase_names
        ['approach', 'descend', 'grasp', 'lift', 'carry', 'release', 'hold']
    """

    phase_names = ["approach", "descend", "grasp", "lift", "carry", "release", "hold"]

    def __init__(
        self,
        env_id: str = "FetchPickAndPlace-v4",
        noise: float = 0.0,
        seed: int | None = None,
        hover: float = 0.05,
        lift: float = 0.05,
        hold_radius: float = 0.03,
    ) -> None:
        super().__init__(env_id, noise, seed)
        self.hover = float(hover)
        self.lift = float(lift)
        self.hold_radius = float(hold_radius)

    def act(self, obs: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        grip = self.part(obs, "grip_pos")
        obj = self.part(obs, "object_pos")
        rel = obj - grip
        width = self.part(obs, "gripper_state").sum(-1)
        finger_speed = self.part(obs, "gripper_vel").abs().sum(-1)
        xy_err = torch.linalg.vector_norm(rel[..., :2], dim=-1)
        z_rel = rel[..., 2]  # < 0: gripper above the object
        obj_goal = goal - obj
        goal_xy = torch.linalg.vector_norm(obj_goal[..., :2], dim=-1)
        goal_dist = torch.linalg.vector_norm(obj_goal, dim=-1)
        zeros3 = torch.zeros_like(grip)

        in_hand = (xy_err < 0.02) & (z_rel.abs() < 0.02)
        settled = (finger_speed < 2e-3) | (
            obj[..., 2] > TABLE_Z + 0.005
        )  # closed, or already lifted
        grasped = in_hand & (width > 0.03) & (width < 0.06) & settled
        goal_on_table = goal[..., 2] < TABLE_Z + 0.02
        release = goal_on_table & (goal_dist < 0.025)
        lifted = obj[..., 2] > TABLE_Z + self.lift - 0.015
        lift = grasped & ~lifted & (goal_xy > 0.03)
        carry = grasped & ~lift
        hold = carry & ~goal_on_table & (goal_dist < self.hold_radius)
        grasp = in_hand & ~grasped & (xy_err < 0.012) & (z_rel.abs() < 0.012)
        descending = grip[..., 2] < obj[..., 2] + self.hover - 0.01
        aligned = xy_err < torch.where(
            descending, torch.full_like(xy_err, 0.02), torch.full_like(xy_err, 0.01)
        )
        descend = aligned & ~grasp

        a_release = _cat(zeros3, 1.0)
        a_lift = _cat(torch.cat([zeros3[..., :2], torch.ones_like(grip[..., 2:3])], -1), -1.0)
        carry_z = torch.where(
            goal_xy > 0.02, torch.maximum(goal[..., 2], obj[..., 2]), goal[..., 2]
        )
        carry_target = torch.cat([goal[..., :2], carry_z.unsqueeze(-1)], -1)
        a_carry = _cat(_sat(carry_target - obj), -1.0)
        a_grasp = _cat(zeros3, -1.0)
        a_descend = _cat(_sat(rel), 1.0)
        above = obj + torch.tensor([0.0, 0.0, self.hover], dtype=obj.dtype, device=obj.device)
        a_approach = _cat(_sat(above - grip), 1.0)
        return _select(
            [
                (release, a_release, 5),
                (lift, a_lift, 3),
                (hold, a_carry, 6),
                (carry, a_carry, 4),
                (grasp, a_grasp, 2),
                (descend, a_descend, 1),
            ],
            a_approach,
            0,
        )


_EXPERTS: dict[str, type[FetchExpert]] = {
    "FetchReach-v4": FetchReachExpert,
    "FetchPush-v4": FetchPushExpert,
    "FetchPickAndPlace-v4": FetchPickAndPlaceExpert,
}


def make_fetch_expert(
    env_id: str,
    env: EnvBase | None = None,
    noise: float = 0.0,
    seed: int | None = None,
    **kwargs: Any,
) -> FetchExpert:
    """Build the scripted expert of a Fetch task.

    Args:
        env_id: ``"FetchReach-v4"``, ``"FetchPush-v4"`` or ``"FetchPickAndPlace-v4"``
            (``-v4`` optional).
        env: optional env to check the expert against (4-dim action, Fetch observation).
        noise: std of Gaussian noise on the motion channels (diversity); 0 = none.
        seed: seeds the noise.
        **kwargs: expert parameters (see each expert class).

    Raises:
        UnknownEnvError: unknown task. SpecMismatchError: ``env`` does not fit.

    Examples:
        >>> make_fetch_expert("FetchPush").phase_names
        ['approach', 'descend', 'push', 'hold']
    """
    env_id = canonical_fetch_id(env_id)
    expert = _EXPERTS[env_id](env_id, noise=noise, seed=seed, **kwargs)
    if env is not None:
        a_dim = env.action_spec.shape[-1]
        obs_spec = env.observation_spec.get("observation", None)
        want = max(s.stop for s in OBS_LAYOUT[env_id].values())
        if a_dim != 4 or obs_spec is None or obs_spec.shape[-1] != want:
            got_obs = None if obs_spec is None else tuple(obs_spec.shape)
            raise SpecMismatchError(
                f"the {env_id} expert needs a 4-dim action and a {want}-dim 'observation'; "
                f"the env has action shape {tuple(env.action_spec.shape)} and observation "
                f"shape {got_obs}. Build the env with make_fetch_env({env_id!r})."
            )
    return expert
