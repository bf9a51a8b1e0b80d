"""What the batched torch worlds (ContinuousWorld, RobotHand) share: the check of their
episode settings, the counter-based random numbers that make every world's episode
starts independent of the order of resets, :class:`WorldPhysics`, the base of their physics
dataclasses (``from_kwargs``, ``cruise_step``), and :class:`BatchedWorld`, the mixin that
holds their common env plumbing (the chunk-execution loop behind ``step_chunk``, the output
tensordict, seeding, the skip tensordict, the reward/done specs and the per-world buffers)
behind explicit hooks for what differs between worlds.

Examples:
    >>> check_world_settings("MyWorld", 8, 200, 0.0)
    torch.Size([8])
    >>> rng = CounterRNG(3, torch.device("cpu"))
    >>> u = rng.uniforms(rng.world_keys(0, torch.arange(4)), torch.zeros(4, dtype=torch.int64))
    >>> u.shape, bool(((u >= 0) & (u < 1)).all())
    (torch.Size([4, 3]), True)
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from typing import Any, Self

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded

__all__ = ["BatchedWorld", "CounterRNG", "WorldPhysics", "check_world_settings"]

_M32 = 0xFFFFFFFF


def check_world_settings(
    env_name: str, batch_size: int | Sequence[int], max_episode_steps: int, time_penalty: float
) -> torch.Size:
    """A batched world's ``batch_size`` as ``torch.Size([N])``, after checking it and the
    episode settings every batched world shares (ContinuousWorld, RobotHand).

    Examples:
        >>> check_world_settings("ContinuousWorldEnv", 4, 400, 0.0)
        torch.Size([4])
    """
    if isinstance(batch_size, int):
        batch_size = [batch_size]
    batch_size = torch.Size(batch_size)
    if len(batch_size) != 1 or batch_size[0] < 1:
        raise ValueError(f"{env_name} needs batch_size=[N] with N >= 1, got {list(batch_size)}")
    if int(max_episode_steps) < 1:
        raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
    if not math.isfinite(float(time_penalty)) or float(time_penalty) < 0:
        raise ValueError(
            f"time_penalty must be a finite number >= 0 (the cost of one step), got {time_penalty}"
        )
    return batch_size


class WorldPhysics:
    """Base of the frozen physics dataclasses of the batched worlds (ContinuousWorldPhysics,
    RobotHandPhysics): :meth:`from_kwargs` and :attr:`cruise_step`.

    A subclass is a dataclass with ``dt`` and ``max_speed`` fields and names its world in
    ``_world`` (a plain class attribute, not a field) for the error messages.

    Examples:
        >>> @dataclasses.dataclass(frozen=True)
        ... class ToyPhysics(WorldPhysics):
        ...     _world = "Toy"
        ...     dt: float = 0.1
        ...     max_speed: float = 2.0
        >>> ToyPhysics.from_kwargs(dt=0.5).cruise_step
        1.0
        >>> ToyPhysics.from_kwargs(speed=1.0)
        Traceback (most recent call last):
        ...
        TypeError: unknown Toy physics argument(s) ['speed']; valid ones: dt, max_speed
    """

    _world: str
    dt: float
    max_speed: float

    @property
    def cruise_step(self) -> float:
        """Largest per-axis displacement in one step (``max_speed * dt``)."""
        return round(self.max_speed * self.dt, 12)

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> Self:
        """Build from keyword arguments, naming any unknown one and the valid ones."""
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in kwargs if k not in names]
        if unknown:
            raise TypeError(
                f"unknown {cls._world} physics argument(s) {unknown}; valid ones: "
                f"{', '.join(names)}"
            )
        return cls(**kwargs)


class CounterRNG:
    """Counter-based uniforms: a pure function of (seed, world, episode, draw).

    A 32-bit multiply-xorshift hash on int64 tensors (values < 2**32, multipliers < 2**31,
    so no product overflows), with every constant a tensor: at reset time the cost is the
    number of torch calls.

    Examples:
        >>> rng = CounterRNG(2, torch.device("cpu"))
        >>> keys = rng.world_keys(7, torch.arange(3))
        >>> torch.equal(rng.uniforms(keys, torch.ones(3, dtype=torch.int64)),
        ...             rng.uniforms(keys, torch.ones(3, dtype=torch.int64)))
        True
    """

    _MULTIPLIERS = (0x7FEB352D, 0x5BD1E995)

    def __init__(self, n_draws: int, device: torch.device) -> None:
        def const(v: int) -> torch.Tensor:
            return torch.tensor(v, dtype=torch.int64, device=device)

        self.m32, self.s15, self.s16, self.s8 = const(_M32), const(15), const(16), const(8)
        self.c1, self.c2 = (const(c) for c in self._MULTIPLIERS)
        self.scale = torch.tensor(1.0 / (1 << 24), device=device)
        # one odd key per draw (Weyl sequence), hashed so that draws are unrelated
        self.draw_keys = self.hash(
            (torch.arange(1, n_draws + 1, device=device) * 0x9E3779B9) & _M32
        )

    def hash(self, x: torch.Tensor) -> torch.Tensor:
        x = x ^ (x >> self.s16)
        x = (x * self.c1) & self.m32
        x = x ^ (x >> self.s15)
        x = (x * self.c2) & self.m32
        return x ^ (x >> self.s16)

    def world_keys(self, seed: int, worlds: torch.Tensor) -> torch.Tensor:
        """Per-world keys for ``seed`` (computed once per seeding)."""
        seed_t = torch.tensor([seed & _M32, (seed >> 32) & _M32], device=worlds.device)
        s = self.hash(self.hash(seed_t[1:]) ^ seed_t[:1])
        return self.hash(s ^ (worlds & self.m32))

    def uniforms(self, keys: torch.Tensor, episode: torch.Tensor) -> torch.Tensor:
        """``[len(keys), n_draws]`` float32 uniforms in ``[0, 1)``."""
        h = self.hash(keys ^ (episode & self.m32))
        u = self.hash(h.unsqueeze(-1) ^ self.draw_keys)
        return (u >> self.s8).to(torch.float32) * self.scale


class BatchedWorld(abc.ABC):
    """Mixin of the batched torch worlds: their shared :class:`~torchrl.envs.EnvBase`
    plumbing, listed before ``EnvBase`` (``class MyWorld(BatchedWorld, EnvBase)``).

    It holds the chunk-execution loop behind ``step_chunk`` (:meth:`_run_chunk`), the
    output tensordict of a step or reset (:meth:`_output`), ``_set_seed``,
    ``_skip_tensordict``, the reward and done specs and the per-world buffers. A world
    provides the hooks for what differs:

    * ``_action_size`` / ``_observation_size``: the last dimension of an action and of
      ``"observation"`` (class attributes);
    * :meth:`_physics`: one step of the worlds a mask selects;
    * :meth:`_observation`: the ``[N, observation_size]`` observation of the current state;
    * :meth:`_observation_entries`: the observation keys of a step's output;
    * :meth:`_chunk_entries`: a chunk's ``[N, L, observation_size]`` stack of observations
      split into the same keys;

    and the state it reads: ``num_worlds``, ``world_offset``, ``_c`` (0-d constants, with
    at least ``"0"``, a float32 zero), ``_rng`` (a :class:`CounterRNG`) and ``_st`` (a
    ``__slots__`` holder of the state tensors, with ``episodes`` ``[N]`` int64).

    Examples:
        >>> from easrl.envs.robot_hand import RobotHandEnv
        >>> env = RobotHandEnv(batch_size=[2])
        >>> isinstance(env, BatchedWorld), env._action_size, env._observation_size
        (True, 4, 17)
        >>> out = env._run_chunk(env.reset(), torch.zeros(2, 3, 4), torch.tensor([3, 1]))
        >>> out["chunk_length"].tolist(), out["chunk_rewards"].shape
        ([3, 1], torch.Size([2, 3, 1]))
    """

    _action_size: int
    _observation_size: int
    num_worlds: int
    world_offset: int
    _c: dict[str, torch.Tensor]
    _rng: CounterRNG
    _st: Any

    # ------------------------------------------------------------------ hooks
    @abc.abstractmethod
    def _physics(
        self, action: torch.Tensor, mask: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Advance the worlds selected by ``mask`` ([N] bool or None = all) by one step
        with ``action`` ``[N, action_size]`` float32; return reward, terminated and
        truncated ``[N, 1]`` (zero/False where masked)."""

    @abc.abstractmethod
    def _observation(self) -> torch.Tensor:
        """The ``[N, observation_size]`` observation of the current state (a new tensor)."""

    @abc.abstractmethod
    def _observation_entries(self) -> dict[str, torch.Tensor]:
        """The observation keys of a step's output, ``"observation"`` first."""

    @abc.abstractmethod
    def _chunk_entries(self, stack: torch.Tensor) -> dict[str, torch.Tensor]:
        """The observation keys of ``("chunk", ...)`` from the ``[N, L,
        observation_size]`` stack of per-step observations."""

    # ------------------------------------------------------------------ construction
    def _set_reward_and_done_specs(self) -> None:
        """``reward`` ``[N, 1]`` float32 and ``done``/``terminated``/``truncated`` ``[N, 1]``
        bool, the specs every batched world shares."""
        n, dev = self.num_worlds, self.device
        self.reward_spec = Unbounded((n, 1), dtype=torch.float32, device=dev)
        self.done_spec = Composite(
            done=Categorical(2, (n, 1), dtype=torch.bool, device=dev),
            terminated=Categorical(2, (n, 1), dtype=torch.bool, device=dev),
            truncated=Categorical(2, (n, 1), dtype=torch.bool, device=dev),
            shape=self.batch_size,
            device=dev,
        )

    def _init_world_buffers(self) -> None:
        """The per-world buffers (world indices, all-False flags, zero rewards), then a
        random seeding; the last step of a world's ``__init__``."""
        n, dev = self.num_worlds, self.device
        self._worlds = torch.arange(n, device=dev, dtype=torch.int64) + self.world_offset
        self._false = torch.zeros(n, 1, device=dev, dtype=torch.bool)
        self._zero_reward = torch.zeros(n, 1, device=dev)
        self._set_seed(None)

    def _move_world_buffers(self) -> None:
        """Move the state and the per-world buffers to ``self.device`` (in ``to``)."""
        dev = self.device
        for name in type(self._st).__slots__:
            setattr(self._st, name, getattr(self._st, name).to(dev))
        self._worlds = self._worlds.to(dev)
        self._world_keys = self._world_keys.to(dev)
        self._false = self._false.to(dev)
        self._zero_reward = self._zero_reward.to(dev)

    # ------------------------------------------------------------------ EnvBase plumbing
    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            seed = int(torch.randint(0, 2**31 - 1, ()).item())
        self._seed = int(seed)
        self._world_keys = self._rng.world_keys(self._seed, self._worlds)
        self._st.episodes = torch.zeros_like(self._st.episodes)

    def _output(
        self,
        reward: torch.Tensor | None,
        terminated: torch.Tensor | None,
        truncated: torch.Tensor | None,
    ) -> TensorDictBase:
        """The output of a step or reset: the observation keys, the done keys (all False
        where ``None``) and ``"reward"`` (left out where ``None``)."""
        if terminated is None:
            terminated = self._false.clone()
        if truncated is None:
            truncated = self._false.clone()
        source = self._observation_entries()
        source["terminated"] = terminated
        source["truncated"] = truncated
        source["done"] = terminated | truncated
        if reward is not None:
            source["reward"] = reward
        return TensorDict._new_unsafe(source, batch_size=self.batch_size, device=self.device)

    def _skip_tensordict(self, tensordict: TensorDictBase) -> TensorDictBase:
        # every world masked out by "_step": nobody moves, reward 0, not done
        return self._output(self._zero_reward.clone(), None, None)

    # ------------------------------------------------------------------ chunks
    def _run_chunk(
        self,
        tensordict: TensorDictBase | None,
        actions: torch.Tensor,
        lengths: torch.Tensor,
        return_stacks: bool = False,
    ) -> TensorDictBase:
        """The body of ``step_chunk`` (see
        :meth:`easrl.envs.continuous_world.ContinuousWorldEnv.step_chunk` for the
        contract): check the arguments, run ``actions[i, :lengths[i]]`` in world ``i``
        until its first done, one :meth:`_physics` call per step for all worlds."""
        n = self.num_worlds
        a = self._action_size
        if actions.ndim != 3 or actions.shape[0] != n or actions.shape[2] != a:
            raise ValueError(
                f"step_chunk: actions must have shape [N={n}, L, {a}], got {list(actions.shape)}"
            )
        if lengths.shape != (n,):
            raise ValueError(
                f"step_chunk: lengths must have shape [{n}], got {list(lengths.shape)}"
            )
        if lengths.dtype.is_floating_point or lengths.dtype == torch.bool:
            raise TypeError(f"step_chunk: lengths must be an integer tensor, got {lengths.dtype}")
        big_l = actions.shape[1]
        dev = self.device
        lengths = lengths.to(dev, torch.int64)
        if bool((lengths < 0).any()) or bool((lengths > big_l).any()):
            raise ValueError(
                f"step_chunk: lengths must lie in [0, L={big_l}], got "
                f"min {int(lengths.min())}, max {int(lengths.max())}"
            )
        actions = actions.to(dev, torch.float32)
        # which (world, t) may run, before early stops; per-step work below avoids Python
        # scalars and indexing writes (each costs a few us at small N)
        allowed = torch.arange(big_l, device=dev) < lengths[:, None]
        step_mask = None if tensordict is None else tensordict.get("_step", None)
        if step_mask is not None:
            allowed &= step_mask.reshape(n, 1).to(dev, torch.bool)
        alive = torch.ones(n, device=dev, dtype=torch.bool)
        terminated = torch.zeros(n, 1, device=dev, dtype=torch.bool)
        truncated = torch.zeros(n, 1, device=dev, dtype=torch.bool)
        rewards: list[torch.Tensor] = []
        actives: list[torch.Tensor] = []
        stacks: list[torch.Tensor] | None = [] if return_stacks else None
        zero = self._c["0"]
        for t in range(big_l):
            active = allowed[:, t] & alive
            n_active = int(active.sum())
            if not n_active:
                break
            reward, term, trunc = self._physics(actions[:, t], None if n_active == n else active)
            rewards.append(reward)
            actives.append(active)
            terminated |= term
            truncated |= trunc
            alive &= ~(term | trunc).view(n)
            if stacks is not None:
                obs = self._observation()
                stacks.append(obs if n_active == n else obs.masked_fill(~active[:, None], zero))
        k = len(rewards)
        chunk_rewards = torch.zeros(n, big_l, 1, device=dev)
        executed = torch.zeros(n, device=dev, dtype=torch.int64)
        if k:
            chunk_rewards[:, :k] = torch.stack(rewards, 1)
            executed = torch.stack(actives, 1).sum(1)
        out = self._output(None, terminated, truncated)
        out.set("chunk_rewards", chunk_rewards)
        out.set("chunk_length", executed)
        if stacks is not None:
            obs = torch.zeros(n, big_l, self._observation_size, device=dev)
            if k:
                obs[:, :k] = torch.stack(stacks, 1)
            chunk = self._chunk_entries(obs)
            out.set("chunk", TensorDict(chunk, batch_size=[n, big_l], device=dev))
        return out
