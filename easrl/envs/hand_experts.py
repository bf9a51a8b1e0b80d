"""The scripted RobotHand expert: proportional velocity control through the base task.

Unlike the ContinuousWorld experts (bang-bang, every switch a jump), this one drives each
velocity channel with a smoothed proportional controller, the way a robot's scripted
demonstrator usually does. Per step, for the phase's position target ``p*`` and angle
target ``theta*``::

    desired_xy  = gain * (p* - p), scaled down to norm <= 1
    desired_rot = clip(turn_gain * (theta* - theta), -1, 1)       (0 in "hold" phases)
    x_vel, y_vel, rotation = v + smoothing * (desired - v)        (v: the current command)

so after a switch the velocity channels *ramp* towards their new targets (closing a
``smoothing`` fraction of the gap per step) and then taper off as the target comes close;
only the grasp channel switches sharply (``+1`` close, ``-1`` open). The expert is
stateless: the current commands are the hand's velocities in the observation.

Phases (:attr:`RobotHandExpert.phase_names`; targets x/y, angle, grasp):

====================  ==========  ==============  =====
``reach``             rod         hold            open
``orient``            rod         rod's angle     open
``grasp``             rod         rod's angle     close
``return``            start       hold            close
``turn``              start       basket's angle  close
``transport``         basket      hold            close
``release``           basket      hold            open
====================  ==========  ==============  =====

A phase ends when its target is reached (within ``pos_tol`` / ``angle_tol``, with the
command below ``settle_speed``) or the env's flags say so (rod held, return leg done).
Demos last about 300 steps with 6 switches, phases 5 to 90 steps. ``"expert_phase"``
(int64) is the ground truth the segmentation is scored against.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from easrl.envs.noise import SeededGaussianNoise, SeededUniformFactor
from easrl.envs.robot_hand import (
    OBSERVATION_LAYOUT,
    OBSERVATION_SIZE,
    RobotHandEnv,
    RobotHandPhysics,
)

PHASE_NAMES: tuple[str, ...] = (
    "reach",
    "orient",
    "grasp",
    "return",
    "turn",
    "transport",
    "release",
)
LUMPY_CONTROL: dict[str, float] = {
    "smoothing": 1.0,
    "gain": 6.0,
    "gain_jitter": 0.5,
    "command_noise": 0.01,
    "grasp_close": 0.5,
    "grasp_open": -0.5,
}
""":class:`RobotHandExpert` settings whose demos look like those recorded from a real robot
hand under proportional control: after a switch a command jumps to saturation, holds it while
the target is far, then decays toward 0 by uneven steps (the gains change by up to ±50% per
step); idle channels jitter by about ±0.02; the grasp channel holds ±0.5 for whole phases.
``make_expert("RobotHand", **LUMPY_CONTROL, seed=0)``."""

_XY_TARGET = ("rod", "rod", "rod", "start", "start", "basket", "basket")
_ANGLE_TARGET = (None, "rod", "rod", "rod", "basket", "basket", "basket")  # None: angle 0


class RobotHandExpert(TensorDictModuleBase):
    """Batched, stateless scripted expert of the RobotHand base task.

    Args:
        physics: the env's :class:`RobotHandPhysics` (to read velocities as commands).
        gain: position gain (1/units): the x/y command saturates farther than ``1 / gain``.
        turn_gain: angle gain (1/rad).
        smoothing: fraction of the gap between the current and the desired velocity command
            closed per step (1: no ramp, the command jumps; smaller: slower ramps).
        pos_tol: a position target is reached within this distance ...
        angle_tol: ... an angle target within this many radians ...
        settle_speed: ... with the channel's command below this (in action units).
        noise: standard deviation of Gaussian noise on the *desired* velocities of the
            three velocity channels (before the smoothing, so the commands stay smooth and
            their own spread is ``noise * sqrt(smoothing / (2 - smoothing))``); 0: none.
        gain_jitter: the position and turn gains change by up to ``±gain_jitter`` (a
            fraction) from step to step and channel to channel, as contact, lag and a real
            controller's own dynamics make a commanded decay lumpy; 0: constant gains.
        command_noise: standard deviation of Gaussian noise on the velocity *commands*
            themselves (after the smoothing: an idle channel jitters around 0); 0: none.
        grasp_close, grasp_open: the grasp channel's value while closing and opening (held
            for whole phases: a constant channel).
        seed: seeds the noise generators.
        observation_key: where the ``[*B, 17]`` observation is read.

    Examples:
        >>> from easrl.envs.robot_hand import RobotHandEnv
        >>> env = RobotHandEnv(batch_size=[8])
        >>> _ = env.set_seed(0)
        >>> expert = RobotHandExpert(env.physics)
        >>> td = env.rollout(500, expert, break_when_all_done=True)
        >>> bool(td["next", "terminated"].any(1).all())
        True
        >>> expert.phase_names[:3]
        ['reach', 'orient', 'grasp']
    """

    def __init__(
        self,
        physics: RobotHandPhysics | None = None,
        gain: float = 3.0,
        turn_gain: float = 1.5,
        smoothing: float = 0.1,
        pos_tol: float = 0.01,
        angle_tol: float = 0.02,
        settle_speed: float = 0.1,
        noise: float = 0.0,
        gain_jitter: float = 0.0,
        command_noise: float = 0.0,
        grasp_close: float = 1.0,
        grasp_open: float = -1.0,
        seed: int | None = None,
        observation_key: str = "observation",
    ) -> None:
        super().__init__()
        for name, value in (("gain", gain), ("turn_gain", turn_gain), ("pos_tol", pos_tol)):
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")
        if not 0 < smoothing <= 1:
            raise ValueError(f"smoothing must lie in (0, 1], got {smoothing}")
        if noise < 0 or command_noise < 0:
            raise ValueError(
                f"noise and command_noise must be >= 0 (standard deviations), got {noise} "
                f"and {command_noise}"
            )
        if not 0 <= gain_jitter < 1:
            raise ValueError(f"gain_jitter must lie in [0, 1) (a fraction), got {gain_jitter}")
        if not (0 < grasp_close <= 1 and -1 <= grasp_open < 0):
            raise ValueError(
                f"grasp_close must lie in (0, 1] and grasp_open in [-1, 0), got {grasp_close} "
                f"and {grasp_open}"
            )
        self.physics = physics if physics is not None else RobotHandPhysics()
        self.gain = float(gain)
        self.turn_gain = float(turn_gain)
        self.smoothing = float(smoothing)
        self.pos_tol = float(pos_tol)
        self.angle_tol = float(angle_tol)
        self.settle_speed = float(settle_speed)
        self.noise = float(noise)
        self.seed = seed
        self._noise = SeededGaussianNoise(self.noise, seed)
        self.gain_jitter = float(gain_jitter)
        self.command_noise = float(command_noise)
        self.grasp_close, self.grasp_open = float(grasp_close), float(grasp_open)
        offset = None if seed is None else int(seed)  # their own streams, from the same seed
        self._jitter = SeededUniformFactor(self.gain_jitter, None if offset is None else offset + 1)
        self._command_noise = SeededGaussianNoise(
            self.command_noise, None if offset is None else offset + 2
        )
        self.phase_names: list[str] = list(PHASE_NAMES)
        self.observation_key = observation_key
        self.in_keys = [observation_key]
        self.out_keys = ["action", "expert_phase"]

    def act(
        self,
        observation: torch.Tensor,
        desired_noise: torch.Tensor | None = None,
        gain_factors: torch.Tensor | None = None,
        command_noise: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Actions ``[*B, 4]`` and phases ``[*B]`` (int64) for observations ``[*B, 17]``;
        ``desired_noise`` ``[*B, 3]`` is added to the desired velocities before smoothing,
        ``gain_factors`` ``[*B, 3]`` multiply the x, y and turn gains, ``command_noise``
        ``[*B, 3]`` is added to the velocity commands after it."""
        if observation.shape[-1] != OBSERVATION_SIZE:
            raise ValueError(
                f"RobotHandExpert: observation must end with {OBSERVATION_SIZE} entries "
                f"(see easrl.envs.robot_hand.OBSERVATION_LAYOUT), got shape "
                f"{list(observation.shape)}"
            )
        batch = observation.shape[:-1]
        obs = observation.reshape(-1, OBSERVATION_SIZE).to(torch.float32)

        def part(name: str) -> torch.Tensor:
            return obs[:, OBSERVATION_LAYOUT[name]]

        ph = self.physics
        pos, angle = part("hand_pos"), part("hand_angle")
        vel = part("hand_vel") / ph.max_speed  # the current commands, in action units
        turn = part("hand_turn") / ph.max_turn
        held, returned = part("held") > 0.5, part("returned") > 0.5
        targets = {"rod": part("rod_pos"), "start": part("start_pos"), "basket": part("basket_pos")}
        angles = {"rod": part("rod_angle"), "basket": part("basket_angle")}

        def norm(x: torch.Tensor) -> torch.Tensor:
            return torch.linalg.vector_norm(x, dim=-1, keepdim=True)

        settled_xy = norm(vel) < self.settle_speed
        settled_rot = turn.abs() < self.settle_speed
        at_rod = (norm(targets["rod"] - pos) < self.pos_tol) & settled_xy
        at_basket = (norm(targets["basket"] - pos) < self.pos_tol) & settled_xy
        aligned = ((angles["rod"] - angle).abs() < self.angle_tol) & settled_rot
        turned = ((angles["basket"] - angle).abs() < self.angle_tol) & settled_rot
        # a phase, once begun, leaves a trace in the state that keeps it going (the hand has
        # turned away from 0, the grip has started to close or open, the hand has left the
        # start): a settling overshoot cannot send the expert back a phase
        turning = angle.abs() > 0.25 * self.physics.min_angle
        left_start = norm(targets["start"] - pos) > 2 * self.physics.return_radius
        # ... and so does a phase's first command, before the state shows it: at the rod, the
        # hand turning towards the rod's angle (orient has begun); near the basket's angle, the
        # hand moving towards the basket (transport has begun). Without these, noisy commands
        # that lift the speed over settle_speed right after a switch sent the expert back a
        # phase for a step or two (labels chattering reach-orient-reach, turn-transport-turn)
        near_rod = norm(targets["rod"] - pos) < 2 * self.pos_tol
        to_rod_angle = (turn * (angles["rod"] - angle) > 0) & (turn.abs() >= self.settle_speed)
        at_basket_angle = (angles["basket"] - angle).abs() < 0.25 * self.physics.min_angle
        to_basket = ((vel * (targets["basket"] - pos)).sum(-1, keepdim=True) > 0) & ~settled_xy
        orienting = near_rod & to_rod_angle
        transporting = at_basket_angle & to_basket
        grip = part("grip")

        def index(k: int) -> torch.Tensor:
            return torch.full_like(held, k, dtype=torch.int64)

        free = torch.where(
            aligned | (grip > 0),
            index(2),
            torch.where(at_rod | turning | orienting, index(1), index(0)),
        )
        placing = torch.where(
            at_basket | (grip < 1),
            index(6),
            torch.where(turned | left_start | transporting, index(5), index(4)),
        )
        carrying = torch.where(returned, placing, index(3))
        phase = torch.where(held, carrying, torch.where(returned, index(6), free))

        xy_target = torch.zeros_like(pos)
        angle_target = torch.zeros_like(angle)
        for k in range(len(PHASE_NAMES)):
            m = phase == k
            xy_target = torch.where(m, targets[_XY_TARGET[k]], xy_target)
            if _ANGLE_TARGET[k] is not None:
                angle_target = torch.where(m, angles[_ANGLE_TARGET[k]], angle_target)
        close = (phase >= 2) & (phase <= 5)
        factors = torch.ones_like(obs[:, :3])
        if gain_factors is not None:
            factors = gain_factors.reshape(-1, 3).to(obs)
        desired_xy = self.gain * factors[:, :2] * (xy_target - pos)
        desired_xy = desired_xy / norm(desired_xy).clamp_min(1.0)
        desired_rot = (self.turn_gain * factors[:, 2:] * (angle_target - angle)).clamp(-1.0, 1.0)
        if desired_noise is not None:
            eps = desired_noise.reshape(-1, 3).to(obs)
            desired_xy, desired_rot = desired_xy + eps[:, :2], desired_rot + eps[:, 2:]
        xy = vel + self.smoothing * (desired_xy - vel)
        rot = turn + self.smoothing * (desired_rot - turn)
        if command_noise is not None:
            eps = command_noise.reshape(-1, 3).to(obs)
            xy, rot = xy + eps[:, :2], rot + eps[:, 2:]
        grasp = torch.where(close, self.grasp_close, self.grasp_open).to(obs.dtype)
        action = torch.cat((xy, rot, grasp), -1).clamp(-1.0, 1.0) + 0.0  # "+ 0": no -0.0
        return action.reshape(*batch, 4), phase.reshape(batch)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        obs = tensordict.get(self.observation_key, None)
        if obs is None:
            raise KeyError(
                f"RobotHandExpert needs {self.observation_key!r} in the tensordict, got "
                f"keys {list(tensordict.keys())}"
            )
        like = obs[..., :3]
        noise = self._noise(like) if self.noise > 0 else None
        factors = self._jitter(like) if self.gain_jitter > 0 else None
        jitter = self._command_noise(like) if self.command_noise > 0 else None
        action, phase = self.act(obs, noise, factors, jitter)
        tensordict.set("action", action)
        tensordict.set("expert_phase", phase)
        return tensordict


def _find_robot_hand(env: Any) -> RobotHandEnv | None:
    seen = 0
    while env is not None and seen < 16:
        if isinstance(env, RobotHandEnv):
            return env
        env = getattr(env, "base_env", None)
        seen += 1
    return None


def make_robot_hand_expert(env: Any | None = None, **kwargs: Any) -> RobotHandExpert:
    """Build the scripted RobotHand expert.

    Args:
        env: the env it will act in (a :class:`RobotHandEnv`, possibly wrapped in a
            ``TransformedEnv``); its physics are used. ``None``: default physics.
        **kwargs: ``physics`` (overrides the env's) and the other arguments of
            :class:`RobotHandExpert`.

    Examples:
        >>> expert = make_robot_hand_expert()
        >>> obs = torch.zeros(1, 17)
        >>> obs[0, 7:10] = torch.tensor([0.5, 0.0, 0.3])  # the rod: position, angle
        >>> action, phase = expert.act(obs)  # at rest: the x command starts its ramp
        >>> [round(a, 3) for a in action[0].tolist()], expert.phase_names[int(phase)]
        ([0.1, 0.0, 0.0, -1.0], 'reach')
    """
    physics = kwargs.pop("physics", None)
    if physics is None and env is not None:
        hand = _find_robot_hand(env)
        if hand is None:
            raise TypeError(
                f"make_robot_hand_expert: env must be (or wrap) a RobotHandEnv, got "
                f"{type(env).__name__}; pass env=None to use the default physics"
            )
        physics = hand.physics
    return RobotHandExpert(physics=physics, **kwargs)


def evaluate_robot_hand_expert(
    n_episodes: int = 100, seed: int = 0, **kwargs: Any
) -> dict[str, float]:
    """Run ``n_episodes`` expert episodes at once (one batched env) and summarise them.

    Args:
        n_episodes: episodes (worlds) to run.
        seed: the env's seed.
        **kwargs: ``max_episode_steps``, :class:`RobotHandPhysics` fields, and
            ``expert_kwargs`` (a dict for :class:`RobotHandExpert`).

    Returns ``success_rate``, ``mean_length``, ``max_length``, ``mean_phase_changes``
    and ``min_phase_length`` (shortest interior phase, steps).

    Examples:
        >>> stats = evaluate_robot_hand_expert(n_episodes=4)
        >>> stats["success_rate"], stats["mean_phase_changes"]
        (1.0, 6.0)
    """
    max_steps = int(kwargs.pop("max_episode_steps", 500))
    expert_kwargs = dict(kwargs.pop("expert_kwargs", {}) or {})
    env = RobotHandEnv(batch_size=[n_episodes], max_episode_steps=max_steps, **kwargs)
    env.set_seed(seed)
    expert = make_robot_hand_expert(env, **expert_kwargs)
    td = env.rollout(max_steps, expert, break_when_any_done=False, break_when_all_done=True)
    done = td["next", "done"].squeeze(-1)
    horizon = torch.full((n_episodes,), td.shape[1], dtype=torch.int64)
    lengths = torch.where(done.any(1), done.float().argmax(1) + 1, horizon)
    phase = td["expert_phase"]
    changes, shortest = [], []
    for i, length in enumerate(lengths.tolist()):
        _, counts = torch.unique_consecutive(phase[i, :length], return_counts=True)
        changes.append(len(counts) - 1)
        if len(counts) > 2:
            shortest.append(int(counts[1:-1].min()))
    return {
        "success_rate": td["next", "terminated"].squeeze(-1).any(1).float().mean().item(),
        "mean_length": lengths.float().mean().item(),
        "max_length": float(lengths.max()),
        "mean_phase_changes": sum(changes) / len(changes),
        "min_phase_length": float(min(shortest)) if shortest else float("nan"),
    }
