"""RobotHand: a batched, kinematic stand-in for the paper's hand robot, native to TorchRL.

The EASRL paper's second base task (a MuJoCo hand that moves to a rod, grasps it, returns
to its start holding it, moves to a basket and releases it) is not public. This is a small
kinematic version of it with the same action channels, ``(x_vel, y_vel, rotation,
grasp)``, as a torch :class:`~torchrl.envs.EnvBase`: ``N`` worlds live in ``[N, ...]``
tensors and one step moves all of them with a handful of tensor ops.

Kinematics (per step, all worlds at once; ``a`` is the action clipped to ``[-1, 1]^4``)::

    v' = a[:2] * max_speed;          p' = clip(p + v' * dt, -box_size, box_size)
    w' = a[2] * max_turn;            theta' = clip(theta + w' * dt, -pi/2, pi/2)
    grip' = clip(grip + a[3] * grip_rate * dt, 0, 1)      # 0 open, 1 closed

so the x/y and rotation channels are velocity commands and the grasp channel closes (``> 0``)
or opens (``< 0``) the hand. The rod is *grasped* when the hand closes fully (``grip``
reaches 1 on this step) within ``grasp_radius`` of the rod and within ``grasp_angle_tol`` of
its angle; it is *held* (moves and turns with the hand) until ``grip`` drops below
``hold_grip``. Holding it within ``return_radius`` of the start, moving slower than
``return_speed``, sets the ``returned`` flag (the task's second leg is done). Releasing it
with ``returned`` set, within ``basket_radius`` of the basket and ``basket_angle_tol`` of the
basket's angle, *succeeds*: ``+200`` and the episode terminates. A release anywhere else
drops the rod where it is and clears ``returned`` (the return leg must be done again).

Reward: ``-(remaining path)`` per step, the straight-line length still to travel
(hand -> rod -> start -> basket before the grasp, hand -> start -> basket while carrying it
back, hand -> basket after the return), plus ``+200`` on success (remaining path 0);
``sparse=True`` drops the per-step term; ``time_penalty=c`` subtracts ``c`` from every
step's reward. ``max_episode_steps`` truncates (``truncated`` only when not terminated).

Layout (every episode draws its own; ``u`` uniform): start ``(u[-0.1, 0.1], -0.7 +
u[-0.1, 0.1])``, rod ``(u[-0.6, 0.6], u[0.2, 0.7])`` with angle ``u[-1.2, 1.2]``, basket
``(+-0.75 + u[-0.1, 0.1], u[-0.4, 0.2])`` (left or right); the rod's angle is ``+-u[0.2,
1.2]`` and the basket's ``u[0.2, 1.2]`` of the other sign (so both turns of the task are at
least 0.2 rad). The hand starts at the start, at rest, angle 0, open. With the defaults
(``dt=0.1``, ``max_speed=0.3``, ``max_turn=0.6``, ``grip_rate=2``) a full-speed step is 0.03
units or 0.06 rad, and closing the hand takes 5 steps: the scripted expert's demos
(:mod:`easrl.envs.hand_experts`) last about 300 steps.

Keys: ``"observation"`` ``[N, 17]`` (see :data:`OBSERVATION_LAYOUT`: hand position,
velocity, angle, angular velocity, grip; rod position, angle; held and returned flags;
start position; basket position, angle), ``"reward"`` ``[N, 1]`` float32,
``"done"``/``"terminated"``/``"truncated"`` ``[N, 1]`` bool; action ``"action"`` ``[N, 4]``
in ``[-1, 1]``. Velocities are in units/s and rad/s.

Beyond the TorchRL API: :meth:`RobotHandEnv.step_chunk` runs a chunk of actions per world
natively (the fast path of :class:`easrl.transform.LatentActionTransform`) and
:meth:`~RobotHandEnv.get_state` reads the state. Randomness is counter-based as in
:mod:`easrl.envs.continuous_world`: world ``i`` of a batched env equals a single env built
with ``world_offset=i`` and the same seed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from easrl.envs.batched_world import (
    BatchedWorld,
    CounterRNG,
    WorldPhysics,
    check_world_settings,
)

OBSERVATION_LAYOUT: dict[str, slice] = {
    "hand_pos": slice(0, 2),
    "hand_vel": slice(2, 4),
    "hand_angle": slice(4, 5),
    "hand_turn": slice(5, 6),
    "grip": slice(6, 7),
    "rod_pos": slice(7, 9),
    "rod_angle": slice(9, 10),
    "held": slice(10, 11),
    "returned": slice(11, 12),
    "start_pos": slice(12, 14),
    "basket_pos": slice(14, 16),
    "basket_angle": slice(16, 17),
}
"""Where each quantity sits in the ``[N, 17]`` observation."""

OBSERVATION_SIZE = 17
ACTION_CHANNELS: tuple[str, ...] = ("x_vel", "y_vel", "rotation", "grasp")
_N_DRAWS = 10


@dataclasses.dataclass(frozen=True)
class RobotHandPhysics(WorldPhysics):
    """Constants of RobotHand (all keyword arguments of the env).

    Attributes:
        dt: time step (s).
        max_speed: hand speed per axis at ``|x_vel| = 1`` (units/s).
        max_turn: angular speed at ``|rotation| = 1`` (rad/s).
        grip_rate: closure per second at ``|grasp| = 1`` (``grip`` runs from 0 to 1).
        box_size: half width of the square workspace ``[-box_size, box_size]^2``.
        grasp_radius: a full closure within this distance of the rod grasps it ...
        grasp_angle_tol: ... when the hand's angle is also this close to the rod's.
        hold_grip: the rod is held while ``grip >= hold_grip`` (after a grasp).
        return_radius: holding the rod this close to the start ...
        return_speed: ... at a speed (units/s) below this completes the return leg.
        basket_radius: a release this close to the basket ...
        basket_angle_tol: ... with the rod's angle this close to the basket's succeeds.
        start_y: mean y of the start; its x and y get ``u[-start_jitter, start_jitter]``.
        start_jitter: see ``start_y``.
        rod_x: the rod's x is ``u[-rod_x, rod_x]``.
        rod_y_low: the rod's y is ``u[rod_y_low, rod_y_high]``.
        rod_y_high: see ``rod_y_low``.
        basket_x: the basket's x is ``+-basket_x + u[-basket_jitter, basket_jitter]``.
        basket_jitter: see ``basket_x``.
        basket_y_low: the basket's y is ``u[basket_y_low, basket_y_high]``.
        basket_y_high: see ``basket_y_low``.
        min_angle: the rod's angle is ``+-u[min_angle, max_angle]`` (rad), the basket's
            ``u[min_angle, max_angle]`` of the other sign.
        max_angle: see ``min_angle``.

    Examples:
        >>> RobotHandPhysics().cruise_step
        0.03
    """

    _world = "RobotHand"
    dt: float = 0.1
    max_speed: float = 0.3
    max_turn: float = 0.6
    grip_rate: float = 2.0
    box_size: float = 1.0
    grasp_radius: float = 0.03
    grasp_angle_tol: float = 0.05
    hold_grip: float = 0.5
    return_radius: float = 0.03
    return_speed: float = 0.05
    basket_radius: float = 0.05
    basket_angle_tol: float = 0.1
    start_y: float = -0.7
    start_jitter: float = 0.1
    rod_x: float = 0.6
    rod_y_low: float = 0.2
    rod_y_high: float = 0.7
    basket_x: float = 0.75
    basket_jitter: float = 0.1
    basket_y_low: float = -0.4
    basket_y_high: float = 0.2
    min_angle: float = 0.2
    max_angle: float = 1.2

    def __post_init__(self) -> None:
        positive = (
            "dt",
            "max_speed",
            "max_turn",
            "grip_rate",
            "box_size",
            "grasp_radius",
            "grasp_angle_tol",
            "return_radius",
            "basket_radius",
            "basket_angle_tol",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"physics {name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.hold_grip < 1:
            raise ValueError(f"physics hold_grip must lie in (0, 1), got {self.hold_grip}")
        if self.rod_y_low > self.rod_y_high or self.basket_y_low > self.basket_y_high:
            raise ValueError(
                "physics rod_y_low / basket_y_low must not exceed rod_y_high / basket_y_high"
            )
        if not 0 <= self.min_angle <= self.max_angle <= math.pi / 2:
            raise ValueError(
                f"physics angles need 0 <= min_angle <= max_angle <= pi/2, got "
                f"{self.min_angle}, {self.max_angle}"
            )


class _State:
    """The mutable per-world state (tensors are replaced, never written in place)."""

    __slots__ = (
        "pos",
        "vel",
        "angle",
        "turn",
        "grip",
        "rod",
        "rod_angle",
        "held",
        "returned",
        "start",
        "basket",
        "basket_angle",
        "steps",
        "episodes",
    )


class RobotHandEnv(BatchedWorld, EnvBase):
    """A batched kinematic hand that carries a rod to a basket (see the module docstring).

    Args:
        batch_size: ``[N]``, the number of worlds (an int is accepted too).
        max_episode_steps: truncation limit per episode.
        sparse: drop the per-step ``-(remaining path)`` reward term (keep the +200 bonus).
        time_penalty: a constant ``c >= 0`` subtracted from every step's reward (0: off).
        device: torch device of all tensors.
        world_offset: index of this env's first world in the counter-based RNG (a single
            env with ``world_offset=i`` reproduces world ``i`` of a batched env).
        **physics: fields of :class:`RobotHandPhysics`.

    Examples:
        >>> env = RobotHandEnv(batch_size=[4])
        >>> _ = env.set_seed(0)
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape
        torch.Size([4, 3, 17])
        >>> out = env.step_chunk(env.reset(), torch.zeros(4, 5, 4), torch.full((4,), 5))
        >>> out["chunk_length"].tolist()
        [5, 5, 5, 5]
    """

    _supports_set_state = False
    _action_size = 4
    _observation_size = OBSERVATION_SIZE

    def __init__(
        self,
        batch_size: Sequence[int] | int | torch.Size = (1,),
        max_episode_steps: int = 500,
        sparse: bool = False,
        time_penalty: float = 0.0,
        device: str | torch.device = "cpu",
        world_offset: int = 0,
        **physics: Any,
    ) -> None:
        batch_size = check_world_settings(
            "RobotHandEnv", batch_size, max_episode_steps, time_penalty
        )
        self.physics = RobotHandPhysics.from_kwargs(**physics)
        super().__init__(device=device, batch_size=batch_size)
        self.max_episode_steps = int(max_episode_steps)
        self.sparse = bool(sparse)
        self.time_penalty = float(time_penalty)
        self.world_offset = int(world_offset)
        self.num_worlds = n = batch_size[0]
        self._action_shape = torch.Size([n, 4])
        self._make_constants()

        self.observation_spec = Composite(
            observation=Unbounded((n, OBSERVATION_SIZE), dtype=torch.float32, device=self.device),
            shape=batch_size,
            device=self.device,
        )
        self.action_spec = Bounded(-1.0, 1.0, (n, 4), dtype=torch.float32, device=self.device)
        self._set_reward_and_done_specs()
        dev = self.device
        st = self._st = _State()
        for name in ("pos", "vel", "rod", "start", "basket"):
            setattr(st, name, torch.zeros(n, 2, device=dev))
        for name in ("angle", "turn", "grip", "rod_angle", "basket_angle"):
            setattr(st, name, torch.zeros(n, 1, device=dev))
        st.held = torch.zeros(n, 1, device=dev, dtype=torch.bool)
        st.returned = torch.zeros(n, 1, device=dev, dtype=torch.bool)
        st.steps = torch.zeros(n, 1, device=dev, dtype=torch.int64)
        st.episodes = torch.zeros(n, device=dev, dtype=torch.int64)
        self._init_world_buffers()

    def _make_constants(self) -> None:
        """0-d / small tensor constants on the env's device (a Python scalar costs a
        conversion per op)."""
        ph = self.physics
        dev = self.device

        def const(value: Any, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.tensor(value, dtype=dtype, device=dev)

        self._c = {
            "dt": const(ph.dt),
            "speed": const(ph.max_speed),
            "turn": const(ph.max_turn),
            "grip_step": const(ph.grip_rate * ph.dt),
            "box": const(ph.box_size),
            "-box": const(-ph.box_size),
            "half_pi": const(math.pi / 2),
            "-half_pi": const(-math.pi / 2),
            "1": const(1.0),
            "-1": const(-1.0),
            "0": const(0.0),
            "grasp_radius": const(ph.grasp_radius),
            "grasp_angle": const(ph.grasp_angle_tol),
            "hold_grip": const(ph.hold_grip),
            "return_radius": const(ph.return_radius),
            "return_speed": const(ph.return_speed),
            "basket_radius": const(ph.basket_radius),
            "basket_angle": const(ph.basket_angle_tol),
            "bonus": const(200.0),
            "penalty": const(self.time_penalty),
            "1i": const(1, torch.int64),
            "0i": const(0, torch.int64),
            "max_steps": const(self.max_episode_steps, torch.int64),
            # layout: value = low + u * span, per draw (start xy, rod xy, rod angle size,
            # basket xy jitter, basket angle size; then the rod-angle and basket sides)
            "low": const(
                [
                    -ph.start_jitter,
                    ph.start_y - ph.start_jitter,
                    -ph.rod_x,
                    ph.rod_y_low,
                    ph.min_angle,
                    -ph.basket_jitter,
                    ph.basket_y_low,
                    ph.min_angle,
                ]
            ),
            "span": const(
                [
                    2 * ph.start_jitter,
                    2 * ph.start_jitter,
                    2 * ph.rod_x,
                    ph.rod_y_high - ph.rod_y_low,
                    ph.max_angle - ph.min_angle,
                    2 * ph.basket_jitter,
                    ph.basket_y_high - ph.basket_y_low,
                    ph.max_angle - ph.min_angle,
                ]
            ),
            "basket_x": const(ph.basket_x),
            "half": const(0.5),
        }
        self._rng = CounterRNG(_N_DRAWS, dev)

    # ------------------------------------------------------------------ state
    def _sample_layout(self) -> dict[str, torch.Tensor]:
        """Start, rod and basket of every world's next episode."""
        c = self._c
        u = self._rng.uniforms(self._world_keys, self._st.episodes)
        v = c["low"] + u[:, :8] * c["span"]
        sides = torch.where(u[:, 8:10] < c["half"], c["-1"], c["1"])
        angle_side, basket_side = sides[:, 0:1], sides[:, 1:2]
        basket_x = basket_side * c["basket_x"] + v[:, 5:6]
        return {
            "start": v[:, 0:2],
            "rod": v[:, 2:4],
            "rod_angle": angle_side * v[:, 4:5],
            "basket": torch.cat((basket_x, v[:, 6:7]), -1),
            "basket_angle": -angle_side * v[:, 7:8],
        }

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        st = self._st
        new = self._sample_layout()
        new["pos"] = new["start"]
        if reset is None:
            for name, value in new.items():
                setattr(st, name, value)
            for name in ("vel", "angle", "turn", "grip"):
                setattr(st, name, torch.zeros_like(getattr(st, name)))
            st.held = torch.zeros_like(st.held)
            st.returned = torch.zeros_like(st.returned)
            st.steps = torch.zeros_like(st.steps)
            st.episodes = st.episodes + self._c["1i"]
        else:
            m = reset.reshape(self.num_worlds, 1).to(torch.bool)
            for name, value in new.items():
                setattr(st, name, torch.where(m, value, getattr(st, name)))
            for name in ("vel", "angle", "turn", "grip"):
                setattr(st, name, getattr(st, name).masked_fill(m, self._c["0"]))
            st.held = st.held & ~m
            st.returned = st.returned & ~m
            st.steps = st.steps.masked_fill(m, self._c["0i"])
            st.episodes = st.episodes + m.view(-1)
        return self._output(None, None, None)

    def get_state(self) -> TensorDictBase:
        """A copy of every world's state (``position``, ``velocity``, ``angle``, ``turn``,
        ``grip``, ``rod``, ``rod_angle``, ``held``, ``returned``, ``start``, ``basket``,
        ``basket_angle``, ``step_count``, ``episode``).

        Examples:
            >>> env = RobotHandEnv(batch_size=[3])
            >>> _ = env.reset()
            >>> env.get_state()["held"].squeeze(-1).tolist()
            [False, False, False]
        """
        st = self._st
        return TensorDict(
            position=st.pos,
            velocity=st.vel,
            angle=st.angle,
            turn=st.turn,
            grip=st.grip,
            rod=st.rod,
            rod_angle=st.rod_angle,
            held=st.held,
            returned=st.returned,
            start=st.start,
            basket=st.basket,
            basket_angle=st.basket_angle,
            step_count=st.steps,
            episode=st.episodes,
            batch_size=self.batch_size,
            device=self.device,
        ).clone()

    # ------------------------------------------------------------------ kinematics
    def _remaining_path(self) -> torch.Tensor:
        """``[N, 1]`` straight-line length still to travel in the task (see module doc)."""
        st = self._st

        def dist(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            return torch.linalg.vector_norm(a - b, dim=-1, keepdim=True)

        last_leg = dist(st.start, st.basket)
        before = dist(st.pos, st.rod) + dist(st.rod, st.start) + last_leg
        carrying = dist(st.pos, st.start) + last_leg
        placing = dist(st.pos, st.basket)
        return torch.where(st.held, torch.where(st.returned, placing, carrying), before)

    def _physics(
        self, action: torch.Tensor, mask: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Advance the worlds selected by ``mask`` ([N] bool or None = all) by one step.

        Returns reward [N, 1], terminated [N, 1], truncated [N, 1] (zero/False where masked).
        """
        c = self._c
        st = self._st
        a = action.clamp(c["-1"], c["1"])
        vel = a[:, 0:2] * c["speed"]
        pos = (st.pos + vel * c["dt"]).clamp(c["-box"], c["box"])
        turn = a[:, 2:3] * c["turn"]
        angle = (st.angle + turn * c["dt"]).clamp(c["-half_pi"], c["half_pi"])
        grip = (st.grip + a[:, 3:4] * c["grip_step"]).clamp(c["0"], c["1"])
        near = torch.linalg.vector_norm(pos - st.rod, dim=-1, keepdim=True) <= c["grasp_radius"]
        aligned = (angle - st.rod_angle).abs() <= c["grasp_angle"]
        closing = (grip >= c["1"]) & (st.grip < c["1"])
        held = st.held | (closing & near & aligned)
        released = held & (grip < c["hold_grip"])
        held = held & ~released
        rod = torch.where(held, pos, st.rod)
        rod_angle = torch.where(held, angle, st.rod_angle)
        at_start = torch.linalg.vector_norm(pos - st.start, dim=-1, keepdim=True)
        slow = torch.linalg.vector_norm(vel, dim=-1, keepdim=True) <= c["return_speed"]
        back = held & (at_start <= c["return_radius"]) & slow
        returned = (st.returned | back) & ~released
        in_basket = (
            torch.linalg.vector_norm(rod - st.basket, dim=-1, keepdim=True) <= c["basket_radius"]
        ) & ((rod_angle - st.basket_angle).abs() <= c["basket_angle"])
        terminated = released & st.returned & in_basket
        if mask is not None:
            m = mask.view(-1, 1)
            pos, vel = torch.where(m, pos, st.pos), torch.where(m, vel, st.vel)
            angle, turn = torch.where(m, angle, st.angle), torch.where(m, turn, st.turn)
            grip = torch.where(m, grip, st.grip)
            held, returned = torch.where(m, held, st.held), torch.where(m, returned, st.returned)
            rod = torch.where(m, rod, st.rod)
            rod_angle = torch.where(m, rod_angle, st.rod_angle)
            terminated = terminated & m
            st.steps = st.steps + m
        else:
            st.steps = st.steps + c["1i"]
        st.pos, st.vel, st.angle, st.turn, st.grip = pos, vel, angle, turn, grip
        st.held, st.returned, st.rod, st.rod_angle = held, returned, rod, rod_angle
        reward = terminated * c["bonus"]
        if not self.sparse:
            reward = reward - self._remaining_path().masked_fill(terminated, c["0"])
        if self.time_penalty:
            reward = reward - c["penalty"]
        truncated = (st.steps >= c["max_steps"]) & ~terminated
        if mask is not None:
            reward = reward.masked_fill(~m, c["0"])
            truncated = truncated & m
        return reward, terminated, truncated

    def _observation(self) -> torch.Tensor:
        st = self._st
        return torch.cat(
            (
                st.pos,
                st.vel,
                st.angle,
                st.turn,
                st.grip,
                st.rod,
                st.rod_angle,
                st.held.to(torch.float32),
                st.returned.to(torch.float32),
                st.start,
                st.basket,
                st.basket_angle,
            ),
            -1,
        )

    def _observation_entries(self) -> dict[str, torch.Tensor]:
        return {"observation": self._observation()}

    def _chunk_entries(self, stack: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"observation": stack}

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action", None)
        if action is None:
            raise KeyError("RobotHandEnv.step: the input tensordict has no 'action' entry")
        if action.shape != self._action_shape:
            raise ValueError(
                f"RobotHandEnv: action must have shape {list(self._action_shape)} "
                f"(batch_size + [4]: x_vel, y_vel, rotation, grasp), got {list(action.shape)}"
            )
        action = action.to(self.device, torch.float32)
        mask = tensordict.get("_step", None)
        if mask is not None:
            mask = mask.reshape(self.num_worlds).to(torch.bool)
        reward, terminated, truncated = self._physics(action, mask)
        return self._output(reward, terminated, truncated)

    # ------------------------------------------------------------------ chunks
    def step_chunk(
        self,
        tensordict: TensorDictBase | None,
        actions: torch.Tensor,
        lengths: torch.Tensor,
        return_stacks: bool = False,
    ) -> TensorDictBase:
        """Execute ``actions[i, :lengths[i]]`` in world ``i``, stopping at its first done.

        Equivalent to that many :meth:`step` calls (same state updates, same rewards), with
        no TensorDict per step; the contract of
        :meth:`easrl.envs.continuous_world.ContinuousWorldEnv.step_chunk`.

        Args:
            tensordict: may hold ``"_step"`` ``[N]`` (worlds that must not move at all);
                ``None`` means all worlds may move.
            actions: ``[N, L, 4]`` primitive actions.
            lengths: ``[N]`` int64 in ``[0, L]``, the number of actions to run per world.
            return_stacks: also return ``("chunk", "observation")`` ``[N, L, 17]``, the
                per-step observations (zeros after a world stopped).

        Returns:
            TensorDict ``[N]`` with ``"observation"`` and the done keys at each world's last
            executed step, ``"chunk_rewards"`` ``[N, L, 1]`` (0 after the stop) and
            ``"chunk_length"`` ``[N]`` int64 (the number of executed steps).

        Examples:
            >>> env = RobotHandEnv(batch_size=[2])
            >>> _ = env.reset()
            >>> out = env.step_chunk(None, torch.ones(2, 4, 4), torch.tensor([4, 1]))
            >>> out["chunk_length"].tolist(), out["chunk_rewards"].shape
            ([4, 1], torch.Size([2, 4, 1]))
        """
        return self._run_chunk(tensordict, actions, lengths, return_stacks)

    def to(self, device: str | torch.device) -> RobotHandEnv:
        """Move the env (specs, state, constants) to ``device``."""
        out = super().to(device)
        self._make_constants()
        self._move_world_buffers()
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(batch_size={list(self.batch_size)}, "
            f"max_episode_steps={self.max_episode_steps}, sparse={self.sparse}, "
            f"time_penalty={self.time_penalty}, device={self.device})"
        )
