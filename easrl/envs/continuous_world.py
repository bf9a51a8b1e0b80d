"""ContinuousWorld: a batched point mass in a 2-D box, native to TorchRL.

The environment of the EASRL paper's first experiments, rebuilt as a torch
:class:`~torchrl.envs.EnvBase`: ``N`` worlds live in ``[N, 2]`` tensors and one step moves
all of them with a handful of tensor ops (no Python loop over worlds).

Physics (per step, all worlds at once; ``a`` is the action clipped to ``[-1, 1]^2``)::

    v' = clamp(v * (1 - damping * dt) + accel * dt * a, -max_speed, max_speed)   # per axis
    p' = p + v' * dt, clipped to the box [-box_size, box_size]^2 (velocity zeroed on a hit)

plus, in ``WallGap``, a thin vertical wall at ``x = 0`` with a gap at the bottom.
The defaults (``dt=0.1``, ``accel=0.5``, ``damping=0.5``, ``max_speed=0.5``, a box of half
width 1, goal radius 0.15) give a cruise speed of 0.05 per step, 14 steps to reach it and
about 7 steps to brake. Actions outside ``[-1, 1]`` are clipped (NaN is not checked, for
speed).

Reward: ``-|p' - g|`` per step plus ``+200`` on reaching the goal disc (``|p' - g| <=
goal_radius``), which terminates the episode; ``sparse=True`` drops the per-step term.
``time_penalty=c`` adds a constant ``-c`` to every step's reward (a pure time penalty).
``max_episode_steps`` truncates (``truncated`` is set only when not terminated).

Variants (start ``s`` and goal ``g``; every position gets a small uniform jitter):

* ``DownAndUp`` / ``PushedDownAndUp``: ``s`` at a random corner, ``g`` at the opposite
  corner (so half the episodes go down, half go up).
* ``DownOnly`` / ``PushedDownOnly``: ``s`` at a top corner, ``g`` at the opposite bottom
  corner. (The "Pushed" variants share their start/goal distribution with the plain ones:
  "pushed" names the demonstrator's action pattern, see :mod:`easrl.envs.cw_experts`.)
* ``WallGap``: the search-heavy task. ``s`` at a top corner, ``g`` at the other top
  corner, a wall at ``x = 0`` whose only gap is at the bottom (``y in [-1, -0.6]``):
  the agent must move *away* from the goal (down), cross, and come back up. Greedy
  primitive-action exploration of the dense reward gets stuck against the wall.

Goals sit close to the top/bottom wall (0.1 from it, inside the goal radius), so an agent
pressed against that wall can reach them.

Keys: ``"observation"`` ``[N, 6]`` = ``(pos_x, pos_y, vel_x, vel_y, goal_x, goal_y)``,
``"achieved_goal"`` ``[N, 2]`` (= position), ``"desired_goal"`` ``[N, 2]`` (= goal),
``"reward"`` ``[N, 1]`` float32, ``"done"``/``"terminated"``/``"truncated"`` ``[N, 1]``
bool; action ``"action"`` ``[N, 2]`` in ``[-1, 1]``. Velocities are in units/s (at most
``max_speed`` per axis), positions in ``[-box_size, box_size]``.

Beyond the TorchRL API: :meth:`ContinuousWorldEnv.step_chunk` runs a chunk of actions per
world natively (the fast path of :class:`easrl.transform.LatentActionTransform`),
:meth:`~ContinuousWorldEnv.reset_to` resets to given states,
:meth:`~ContinuousWorldEnv.get_state` reads them, and ``render()`` draws a world.

Randomness is counter-based: world ``i``'s ``k``-th episode start is a hash of
``(seed, world_offset + i, k)``. So resets do not depend on the order in which worlds are
reset, and world ``i`` of a batched env equals a single env built with
``world_offset=i`` and the same seed.

The variant names and :class:`ContinuousWorldPhysics` (the constants above) live in
:mod:`easrl.envs.cw_physics`, re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from easrl.envs.batched_world import BatchedWorld, CounterRNG, check_world_settings
from easrl.envs.cw_physics import OBSERVATION_KEYS, VARIANTS, ContinuousWorldPhysics, check_variant

__all__ = [
    "OBSERVATION_KEYS",
    "VARIANTS",
    "ContinuousWorldEnv",
    "ContinuousWorldPhysics",
    "check_variant",
]


class _State:
    """The mutable per-world state (tensors are replaced, never written in place)."""

    __slots__ = ("pos", "vel", "goal", "steps", "episodes")


class ContinuousWorldEnv(BatchedWorld, EnvBase):
    """A batched 2-D point-mass world (see the module docstring for physics and variants).

    Args:
        variant: one of :data:`VARIANTS`.
        batch_size: ``[N]``, the number of worlds (an int is accepted too).
        max_episode_steps: truncation limit per episode.
        sparse: drop the per-step ``-|p - g|`` reward term (keep only the +200 bonus).
        time_penalty: a constant ``c >= 0`` subtracted from every step's reward (0: off).
        device: torch device of all tensors.
        world_offset: index of this env's first world in the counter-based RNG (a single
            env with ``world_offset=i`` reproduces world ``i`` of a batched env).
        **physics: fields of :class:`ContinuousWorldPhysics`.

    Examples:
        >>> env = ContinuousWorldEnv("DownOnly", batch_size=[4])
        >>> _ = env.set_seed(0)
        >>> td = env.rollout(3)
        >>> td["next", "observation"].shape
        torch.Size([4, 3, 6])
        >>> out = env.step_chunk(env.reset(), torch.zeros(4, 5, 2), torch.full((4,), 5))
        >>> out["chunk_length"].tolist()
        [5, 5, 5, 5]
    """

    _supports_set_state = False
    _action_size = 2
    _observation_size = 6

    def __init__(
        self,
        variant: str = "DownOnly",
        batch_size: Sequence[int] | int | torch.Size = (1,),
        max_episode_steps: int = 400,
        sparse: bool = False,
        time_penalty: float = 0.0,
        device: str | torch.device = "cpu",
        world_offset: int = 0,
        **physics: Any,
    ) -> None:
        self.variant = check_variant(variant)
        batch_size = check_world_settings(
            "ContinuousWorldEnv", batch_size, max_episode_steps, time_penalty
        )
        self.physics = ContinuousWorldPhysics.from_kwargs(**physics)
        super().__init__(device=device, batch_size=batch_size)
        self.max_episode_steps = int(max_episode_steps)
        self.sparse = bool(sparse)
        self.time_penalty = float(time_penalty)
        self.world_offset = int(world_offset)
        self.num_worlds = n = batch_size[0]
        dev = self.device
        ph = self.physics
        self._has_wall = self.variant == "WallGap"
        self._cpu = self.device.type == "cpu"
        if self._has_wall and ph.max_speed * ph.dt > 2 * ph.wall_half_thickness:
            raise ValueError(
                f"WallGap: one step (max_speed * dt = {ph.max_speed * ph.dt}) must not be "
                f"longer than the wall is thick (2 * wall_half_thickness = "
                f"{2 * ph.wall_half_thickness}); lower max_speed or dt, or thicken the wall"
            )
        self._decay = ph.decay
        self._dv = ph.accel * ph.dt

        def const(value: float, dtype: torch.dtype = torch.float32) -> torch.Tensor:
            return torch.tensor(value, dtype=dtype, device=dev)

        self._c = {
            "decay": const(ph.decay),
            "dv": const(self._dv),
            "dt": const(ph.dt),
            "1": const(1.0),
            "-1": const(-1.0),
            "0": const(0.0),
            "vmax": const(ph.max_speed),
            "-vmax": const(-ph.max_speed),
            "box": const(ph.box_size),
            "-box": const(-ph.box_size),
            "radius": const(ph.goal_radius),
            "bonus": const(200.0),
            "penalty": const(self.time_penalty),
            "w": const(ph.wall_half_thickness),
            "-w": const(-ph.wall_half_thickness),
            "gap_low": const(ph.gap_low),
            "gap_high": const(ph.gap_high),
            "1i": const(1, torch.int64),
            "0i": const(0, torch.int64),
            "max_steps": const(self.max_episode_steps, torch.int64),
        }
        corner = ph.box_size - ph.corner_inset
        goal_y = ph.box_size - ph.goal_wall_gap
        up_down = self.variant in ("DownAndUp", "PushedDownAndUp")
        goal_y_sign = 1.0 if self._has_wall else -1.0  # WallGap: the goal is at the top too
        self._c.update(
            half=const(0.5),
            side_free=torch.tensor([1.0, 1.0 if up_down else 0.0], device=dev),
            side_fixed=torch.tensor([0.0, 0.0 if up_down else 1.0], device=dev),
            start_pos=torch.tensor([corner, corner], device=dev),
            start_jit=torch.tensor([ph.start_jitter] * 2, device=dev),
            start_jit2=torch.tensor([2 * ph.start_jitter] * 2, device=dev),
            goal_pos=torch.tensor([-corner, goal_y_sign * goal_y], device=dev),
            goal_jit=torch.tensor([ph.goal_jitter_x, ph.goal_jitter_y], device=dev),
            goal_jit2=torch.tensor([2 * ph.goal_jitter_x, 2 * ph.goal_jitter_y], device=dev),
        )
        self._rng = CounterRNG(6, dev)
        self._action_shape = torch.Size([n, 2])

        lim = ph.box_size
        self.observation_spec = Composite(
            observation=Unbounded((n, 6), dtype=torch.float32, device=dev),
            achieved_goal=Bounded(-lim, lim, (n, 2), dtype=torch.float32, device=dev),
            desired_goal=Bounded(-lim, lim, (n, 2), dtype=torch.float32, device=dev),
            shape=batch_size,
            device=dev,
        )
        self.action_spec = Bounded(-1.0, 1.0, (n, 2), dtype=torch.float32, device=dev)
        self._set_reward_and_done_specs()

        self._st = _State()  # plain holder: nn.Module.__setattr__ costs ~4 us per tensor
        self._st.pos = torch.zeros(n, 2, device=dev)
        self._st.vel = torch.zeros(n, 2, device=dev)
        self._st.goal = torch.zeros(n, 2, device=dev)
        self._st.steps = torch.zeros(n, 1, device=dev, dtype=torch.int64)
        self._st.episodes = torch.zeros(n, device=dev, dtype=torch.int64)
        self._init_world_buffers()

    # ------------------------------------------------------------------ state
    def _sample_starts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Start positions and goals ``[N, 2]`` of every world's next episode."""
        c = self._c
        u = self._rng.uniforms(self._world_keys, self._st.episodes)
        # corner side per axis (-1 / +1); the top-only variants pin the y side to +1
        side = torch.where(u[:, :2] < c["half"], c["-1"], c["1"])
        side = side * c["side_free"] + c["side_fixed"]
        start = side * c["start_pos"] + u[:, 2:4] * c["start_jit2"] - c["start_jit"]
        goal = side * c["goal_pos"] + u[:, 4:6] * c["goal_jit2"] - c["goal_jit"]
        if self.physics.goal_fraction != 1.0:
            goal = start + self.physics.goal_fraction * (goal - start)
        return start, goal

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        st = self._st
        # draw for every world and keep the reset ones: no index gathers/scatters (cheaper
        # than nonzero + index_put at any N this env is meant for); out of place, as
        # earlier outputs alias the state tensors
        start, goal = self._sample_starts()
        if reset is None:
            st.pos, st.goal = start, goal
            st.vel = torch.zeros_like(st.vel)
            st.steps = torch.zeros_like(st.steps)
            st.episodes = st.episodes + self._c["1i"]
        else:
            m = reset.reshape(self.num_worlds, 1).to(torch.bool)
            st.pos = torch.where(m, start, st.pos)
            st.goal = torch.where(m, goal, st.goal)
            st.vel = st.vel.masked_fill(m, self._c["0"])
            st.steps = st.steps.masked_fill(m, self._c["0i"])
            st.episodes = st.episodes + m.view(-1)
        return self._output(None, None, None)

    def reset_to(
        self,
        position: torch.Tensor,
        goal: torch.Tensor,
        velocity: torch.Tensor | None = None,
    ) -> TensorDictBase:
        """Reset every world to the given state (``[N, 2]`` each) and return the reset data.

        Useful to replay a recorded start or to compare batched and single envs.

        Examples:
            >>> env = ContinuousWorldEnv("DownOnly", batch_size=[1])
            >>> td = env.reset_to(torch.tensor([[-0.8, 0.8]]), torch.tensor([[0.8, -0.9]]))
            >>> td["achieved_goal"].mul(10).round().tolist()
            [[-8.0, 8.0]]
        """
        shape = self._action_shape
        for name, val in (("position", position), ("goal", goal), ("velocity", velocity)):
            if val is not None and tuple(val.shape) != tuple(shape):
                raise ValueError(
                    f"reset_to: {name} must have shape {list(shape)}, got {list(val.shape)}"
                )
        dev = self.device
        self._st.pos = position.to(dev, torch.float32).clone()
        self._st.goal = goal.to(dev, torch.float32).clone()
        self._st.vel = (
            torch.zeros_like(self._st.pos)
            if velocity is None
            else velocity.to(dev, torch.float32).clone()
        )
        self._st.steps = torch.zeros_like(self._st.steps)
        return self._output(None, None, None)

    def get_state(self) -> TensorDictBase:
        """A copy of the state of every world: ``position``, ``velocity``, ``goal`` ``[N, 2]``,
        ``step_count`` ``[N, 1]`` (steps in the current episode) and ``episode`` ``[N]``
        (resets so far since the last seeding).

        Examples:
            >>> env = ContinuousWorldEnv("DownOnly", batch_size=[3])
            >>> _ = env.reset()
            >>> env.get_state()["step_count"].squeeze(-1).tolist()
            [0, 0, 0]
        """
        st = self._st
        return TensorDict(
            position=st.pos,
            velocity=st.vel,
            goal=st.goal,
            step_count=st.steps,
            episode=st.episodes,
            batch_size=self.batch_size,
            device=self.device,
        ).clone()

    # ------------------------------------------------------------------ physics
    def _physics(
        self, action: torch.Tensor, mask: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Advance the worlds selected by ``mask`` ([N] bool or None = all) by one step.

        Returns reward [N, 1], terminated [N, 1], truncated [N, 1] (zero/False where masked).
        At small N a step costs the number of torch calls, not the arithmetic: few ops,
        constants as 0-d tensors (a Python scalar costs a conversion per call), plain
        mul/add (no fused ops, so a batched env rounds exactly like N single ones).
        """
        c = self._c
        vel = self._st.vel * c["decay"] + action.clamp(c["-1"], c["1"]) * c["dv"]
        vel.clamp_(c["-vmax"], c["vmax"])
        pos = self._st.pos + vel * c["dt"]
        clipped = pos.clamp(c["-box"], c["box"])
        vel.masked_fill_(clipped != pos, c["0"])
        if self._has_wall:
            clipped, vel = self._wall(self._st.pos, clipped, vel)
        if mask is not None:
            m = mask.view(-1, 1)
            clipped = torch.where(m, clipped, self._st.pos)
            vel = torch.where(m, vel, self._st.vel)
            self._st.steps += m
        else:
            self._st.steps += c["1i"]
        self._st.pos = clipped
        self._st.vel = vel
        dist = torch.linalg.vector_norm(clipped - self._st.goal, dim=-1, keepdim=True)
        terminated = dist <= c["radius"]
        reward = terminated * c["bonus"]
        if not self.sparse:
            reward -= dist
        if self.time_penalty:
            reward -= c["penalty"]
        truncated = (self._st.steps >= c["max_steps"]).logical_and_(~terminated)
        if mask is not None:
            reward.masked_fill_(~m, c["0"])
            terminated &= m
            truncated &= m
        return reward, terminated, truncated

    def _wall(
        self, old: torch.Tensor, new: torch.Tensor, vel: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Resolve collisions with the WallGap wall, a slab ``|x| < w`` open on the gap.

        A step never moves farther than the slab is thick (checked at construction), so a
        step collides iff it ends inside the slab outside the gap: coming from the side,
        the mass stops at the face it came from; moving inside the gap, at the gap's edge.
        """
        c = self._c
        nx, ny = new.unbind(-1)
        collide = (nx.abs() < c["w"]) & ((ny > c["gap_high"]) | (ny < c["gap_low"]))
        if self._cpu and not bool(collide.any()):
            return new, vel
        ox = old[:, 0]
        from_side = collide & (ox.abs() >= c["w"])
        in_gap = collide & ~from_side
        nx = torch.where(from_side, torch.where(ox < c["0"], c["-w"], c["w"]), nx)
        ny = torch.where(in_gap, ny.clamp(c["gap_low"], c["gap_high"]), ny)
        vel = vel.masked_fill(torch.stack((from_side, in_gap), -1), c["0"])
        return torch.stack((nx, ny), -1), vel

    # ------------------------------------------------------------------ observations
    def _observation(self) -> torch.Tensor:
        st = self._st
        return torch.cat((st.pos, st.vel, st.goal), -1)

    def _observation_entries(self) -> dict[str, torch.Tensor]:
        st = self._st  # the cat inline (not via _observation): one Python call less a step
        return {
            "observation": torch.cat((st.pos, st.vel, st.goal), -1),
            "achieved_goal": st.pos,
            "desired_goal": st.goal,
        }

    def _chunk_entries(self, stack: torch.Tensor) -> dict[str, torch.Tensor]:
        return {
            "observation": stack,
            "achieved_goal": stack[..., :2].clone(),
            "desired_goal": stack[..., 4:].clone(),
        }

    def _check_action(self, action: torch.Tensor | None, shape: torch.Size) -> torch.Tensor:
        """Validate an unusual action (slow path) and return it as float32 on our device."""
        if action is None:
            raise KeyError("ContinuousWorldEnv.step: the input tensordict has no 'action' entry")
        if action.shape != shape:
            raise ValueError(
                f"ContinuousWorldEnv: action must have shape {list(shape)} "
                f"(batch_size + [2]: x_acc, y_acc), got {list(action.shape)}"
            )
        if not (action.dtype.is_floating_point or action.dtype == torch.int64):
            raise TypeError(
                f"ContinuousWorldEnv: action must be a float tensor, got {action.dtype}"
            )
        return action.to(self.device, torch.float32)

    def _step_proc_data(self, next_tensordict_out: TensorDictBase) -> TensorDictBase:
        # _step already writes every done key and a [N, 1] float32 reward: skip the generic
        # reshape / completion pass (kept when type checks are on)
        if self.run_type_checks:
            return super()._step_proc_data(next_tensordict_out)
        return next_tensordict_out

    def _reset_proc_data(
        self, tensordict: TensorDictBase | None, tensordict_reset: TensorDictBase
    ) -> TensorDictBase:
        # _reset returns every done key (all False) and, for the worlds not reset, their
        # current state, so merging is a plain update: skip the generic masked merge and
        # the done checks (kept when type checks are on)
        if self.run_type_checks or tensordict is None:
            return super()._reset_proc_data(tensordict, tensordict_reset)
        tensordict.pop("_reset", None)
        return tensordict.update(tensordict_reset)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action", None)
        if (
            action is None
            or action.shape != self._action_shape
            or action.dtype is not torch.float32
            or action.device != self.device
        ):
            action = self._check_action(action, self._action_shape)
        mask = tensordict.get("_step", None)
        if mask is not None:
            mask = mask.reshape(self.num_worlds)
        reward, terminated, truncated = self._physics(action, mask)
        return self._output(reward, terminated, truncated)

    def compute_reward(
        self, achieved_goal: torch.Tensor, desired_goal: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Reward ``[*B, 1]`` and terminated ``[*B, 1]`` for any achieved/desired goals
        ``[*B, 2]`` (e.g. relabelled ones), with this env's radius, ``sparse`` and
        ``time_penalty`` settings: the same formula as a step.

        Examples:
            >>> env = ContinuousWorldEnv("DownOnly", batch_size=[1])
            >>> r, t = env.compute_reward(torch.zeros(2, 2), torch.tensor([[0.1, 0.0], [1.0, 0.0]]))
            >>> r.squeeze(-1).tolist(), t.squeeze(-1).tolist()
            ([199.89999389648438, -1.0], [True, False])
        """
        c = self._c
        dev = self.device
        dist = torch.linalg.vector_norm(
            achieved_goal.to(dev, torch.float32) - desired_goal.to(dev, torch.float32),
            dim=-1,
            keepdim=True,
        )
        terminated = dist <= c["radius"]
        reward = terminated * c["bonus"]
        if not self.sparse:
            reward -= dist
        if self.time_penalty:
            reward -= c["penalty"]
        return reward, terminated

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
        one tensor op per step for all worlds and no TensorDict per step.

        Args:
            tensordict: may hold ``"_step"`` ``[N]`` (worlds that must not move at all);
                ``None`` means all worlds may move.
            actions: ``[N, L, 2]`` primitive actions.
            lengths: ``[N]`` int64 in ``[0, L]``, the number of actions to run per world.
            return_stacks: also return ``("chunk", key)`` ``[N, L, ...]`` per-step stacks
                of each observation key (zeros after a world stopped).

        Returns:
            TensorDict ``[N]`` with the observation keys at each world's last executed step,
            ``"done"``/``"terminated"``/``"truncated"`` ``[N, 1]`` at that step,
            ``"chunk_rewards"`` ``[N, L, 1]`` (0 after the stop) and ``"chunk_length"``
            ``[N]`` int64 (the number of executed steps).

        Examples:
            >>> env = ContinuousWorldEnv("DownAndUp", batch_size=[2])
            >>> _ = env.reset()
            >>> out = env.step_chunk(None, torch.ones(2, 4, 2), torch.tensor([4, 1]))
            >>> out["chunk_length"].tolist(), out["chunk_rewards"].shape
            ([4, 1], torch.Size([2, 4, 1]))
        """
        return self._run_chunk(tensordict, actions, lengths, return_stacks)

    # ------------------------------------------------------------------ render
    def render(self, index: int | None = 0, size: int = 128, mode: str = "rgb_array") -> np.ndarray:
        """Draw world ``index`` (or all worlds when ``None``) as an RGB uint8 image.

        Returns ``[size, size, 3]`` (or ``[N, size, size, 3]``): white box, grey wall
        (WallGap), green goal disc, blue agent.

        Examples:
            >>> env = ContinuousWorldEnv("WallGap", batch_size=[2])
            >>> _ = env.reset()
            >>> env.render().shape, env.render(index=None).dtype
            ((128, 128, 3), dtype('uint8'))
        """
        if mode != "rgb_array":
            raise ValueError(f"render: only mode='rgb_array' is supported, got {mode!r}")
        if index is None:
            return np.stack([self.render(i, size) for i in range(self.num_worlds)])
        if not -self.num_worlds <= index < self.num_worlds:
            raise IndexError(f"render: index {index} out of range for {self.num_worlds} worlds")
        ph = self.physics
        lim = ph.box_size
        px = (np.arange(size) + 0.5) / size * 2 * lim - lim
        xx, yy = np.meshgrid(px, -px)  # image row 0 is the top of the box
        img = np.full((size, size, 3), 255, np.uint8)
        border = max(1, size // 64)
        img[:border], img[-border:], img[:, :border], img[:, -border:] = 0, 0, 0, 0
        if self._has_wall:
            wall = (np.abs(xx) < ph.wall_half_thickness) & ((yy < ph.gap_low) | (yy > ph.gap_high))
            img[wall] = (110, 110, 110)
        gx, gy = self._st.goal[index].tolist()
        img[(xx - gx) ** 2 + (yy - gy) ** 2 <= ph.goal_radius**2] = (60, 190, 80)
        ax, ay = self._st.pos[index].tolist()
        agent_r = max(0.04 * lim, 1.5 * 2 * lim / size)
        img[(xx - ax) ** 2 + (yy - ay) ** 2 <= agent_r**2] = (40, 80, 220)
        return img

    def to(self, device: str | torch.device) -> ContinuousWorldEnv:
        """Move the env (specs, state, constants) to ``device``."""
        out = super().to(device)
        dev = self.device
        self._cpu = dev.type == "cpu"
        self._c = {k: v.to(dev) for k, v in self._c.items()}
        self._rng = CounterRNG(6, dev)
        self._move_world_buffers()
        return out

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(variant={self.variant!r}, batch_size={list(self.batch_size)}, "
            f"max_episode_steps={self.max_episode_steps}, sparse={self.sparse}, "
            f"time_penalty={self.time_penalty}, "
            f"device={self.device})"
        )
