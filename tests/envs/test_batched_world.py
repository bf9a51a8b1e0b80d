"""The shared part of the batched worlds, on a toy world that is nothing but its hooks.

The chunk loop of :class:`easrl.envs.batched_world.BatchedWorld` is tested here apart from
any physics: each world of ``_Counter`` adds its action to a counter, terminates when the
counter reaches 3 and truncates after ``max_steps`` steps, so where every world stops is
known in advance.
"""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from easrl.envs.batched_world import BatchedWorld, CounterRNG
from easrl.envs.continuous_world import ContinuousWorldEnv
from easrl.envs.robot_hand import RobotHandEnv


class _State:
    __slots__ = ("count", "steps", "episodes")


class _Counter(BatchedWorld):
    """``N`` counters; observation ``(count, -count, steps)``; not an EnvBase."""

    _action_size = 1
    _observation_size = 3

    def __init__(self, n: int, max_steps: int = 100) -> None:
        self.num_worlds, self.world_offset = n, 0
        self.device, self.batch_size = torch.device("cpu"), torch.Size([n])
        self._c = {"0": torch.tensor(0.0)}
        self.max_steps = max_steps
        self._st = _State()
        self._st.count = torch.zeros(n, 1)
        self._st.steps = torch.zeros(n, 1, dtype=torch.int64)
        self._st.episodes = torch.zeros(n, dtype=torch.int64)
        self._rng = CounterRNG(1, self.device)
        self._init_world_buffers()
        self.calls: list[torch.Tensor | None] = []

    def _physics(self, action, mask):
        self.calls.append(mask)
        m = torch.ones(self.num_worlds, 1, dtype=torch.bool) if mask is None else mask.view(-1, 1)
        self._st.count = torch.where(m, self._st.count + action, self._st.count)
        self._st.steps = self._st.steps + m
        terminated = (self._st.count >= 3) & m
        truncated = (self._st.steps >= self.max_steps) & ~terminated & m
        return action * m, terminated, truncated

    def _observation(self):
        st = self._st
        return torch.cat((st.count, -st.count, st.steps.to(torch.float32)), -1)

    def _observation_entries(self):
        return {"observation": self._observation(), "count": self._st.count}

    def _chunk_entries(self, stack):
        return {"observation": stack, "count": stack[..., :1].clone()}


def test_chunk_stops_each_world_at_its_first_done() -> None:
    world = _Counter(4, max_steps=2)
    actions = torch.tensor([1.0, 2.0, 0.0, 3.0]).view(4, 1, 1).expand(4, 5, 1)
    out = world._run_chunk(None, actions, torch.tensor([5, 5, 1, 0]), return_stacks=True)
    # world 0 truncates after 2 steps, world 1 terminates at its 2nd step (count 4),
    # world 2 runs its one action, world 3 none
    assert out["chunk_length"].tolist() == [2, 2, 1, 0]
    assert out["terminated"].view(-1).tolist() == [False, True, False, False]
    assert out["truncated"].view(-1).tolist() == [True, False, False, False]
    assert out["done"].view(-1).tolist() == [True, True, False, False]
    assert out["chunk_rewards"].squeeze(-1).tolist() == [
        [1.0, 1.0, 0.0, 0.0, 0.0],
        [2.0, 2.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0],
    ]
    assert out["count"].view(-1).tolist() == [2.0, 4.0, 0.0, 0.0]
    # the stack holds each executed step's observation, zeros after the stop; the loop
    # ends once no world is left (2 physics calls, not 5), masking only while needed
    stack = out["chunk", "observation"]
    assert stack.shape == (4, 5, 3)
    assert stack[0, :2].tolist() == [[1.0, -1.0, 1.0], [2.0, -2.0, 2.0]]
    assert stack[2, 0].tolist() == [0.0, -0.0, 1.0] and not stack[2, 1:].any()
    assert not stack[3].any() and not stack[:, 2:].any()
    assert torch.equal(out["chunk", "count"], stack[..., :1])
    assert len(world.calls) == 2 and world.calls[0].tolist() == [True, True, True, False]


def test_chunk_honours_the_step_mask_and_calls_physics_unmasked_when_all_run() -> None:
    world = _Counter(3)
    td = TensorDict(_step=torch.tensor([[True], [False], [True]]), batch_size=[3])
    out = world._run_chunk(td, torch.ones(3, 2, 1), torch.full((3,), 2, dtype=torch.int32))
    assert out["chunk_length"].tolist() == [2, 0, 2]
    assert "chunk" not in out.keys()
    world = _Counter(3)
    world._run_chunk(None, torch.ones(3, 2, 1, dtype=torch.float64), torch.full((3,), 2))
    assert world.calls == [None, None]


def test_chunk_of_nothing() -> None:
    world = _Counter(2)
    out = world._run_chunk(None, torch.ones(2, 3, 1), torch.zeros(2, dtype=torch.int64), True)
    assert out["chunk_length"].tolist() == [0, 0] and not world.calls
    assert out["chunk_rewards"].shape == (2, 3, 1) and not out["chunk_rewards"].any()
    assert out["chunk", "observation"].shape == (2, 3, 3)


@pytest.mark.parametrize(
    ("actions", "lengths", "error", "message"),
    [
        (torch.ones(2, 3, 2), torch.full((2,), 3), ValueError, r"\[N=2, L, 1\], got \[2, 3, 2\]"),
        (torch.ones(2, 3), torch.full((2,), 3), ValueError, "actions must have shape"),
        (torch.ones(2, 3, 1), torch.full((3,), 3), ValueError, r"lengths must have shape \[2\]"),
        (torch.ones(2, 3, 1), torch.full((2,), 3.0), TypeError, "integer tensor"),
        (torch.ones(2, 3, 1), torch.ones(2, dtype=torch.bool), TypeError, "integer tensor"),
        (torch.ones(2, 3, 1), torch.tensor([4, 0]), ValueError, r"\[0, L=3\], got min 0, max 4"),
    ],
)
def test_chunk_argument_checks(actions, lengths, error, message) -> None:
    world = _Counter(2)
    with pytest.raises(error, match=message):
        world._run_chunk(None, actions, lengths)
    assert not world.calls


def test_output_and_skip() -> None:
    world = _Counter(2)
    out = world._output(None, None, torch.tensor([[True], [False]]))
    assert list(out.keys()) == ["observation", "count", "terminated", "truncated", "done"]
    assert out["done"].view(-1).tolist() == [True, False]
    skip = world._skip_tensordict(out)
    assert not skip["reward"].any() and not skip["done"].any()
    assert skip["reward"].shape == (2, 1) and skip["reward"].dtype == torch.float32


def test_buffers_and_seeding() -> None:
    world = _Counter(3)
    assert world._worlds.tolist() == [0, 1, 2] and world._zero_reward.shape == (3, 1)
    world._st.episodes = world._st.episodes + 2
    world._set_seed(5)
    keys = world._world_keys
    assert world._seed == 5 and not world._st.episodes.any()
    world._set_seed(5)
    assert torch.equal(world._world_keys, keys)
    world._move_world_buffers()  # to its own device: the same values
    assert torch.equal(world._world_keys, keys) and world._st.count.shape == (3, 1)


@pytest.mark.parametrize(
    ("env_class", "args"), [(ContinuousWorldEnv, ("WallGap",)), (RobotHandEnv, ())]
)
def test_both_worlds_are_batched_worlds(env_class, args) -> None:
    env = env_class(*args, batch_size=[3])
    assert isinstance(env, BatchedWorld)
    assert env.action_spec.shape[-1] == env._action_size
    assert env.observation_spec["observation"].shape[-1] == env._observation_size
    out = env.step_chunk(
        env.reset(), torch.zeros(3, 2, env._action_size), torch.full((3,), 2), True
    )
    assert out["chunk", "observation"].shape == (3, 2, env._observation_size)


def test_a_world_without_its_hooks_is_refused() -> None:
    class Incomplete(BatchedWorld):
        _action_size, _observation_size = 1, 1

        def _physics(self, action, mask):
            raise AssertionError

    with pytest.raises(TypeError, match="abstract"):
        Incomplete()
