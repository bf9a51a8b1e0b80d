"""HER on tasks that end at success (PointMaze): relabelled copies terminate at their success.

Fetch (never terminates) must relabel exactly as before: the reference below is the
relabelling code as it was before termination was handled.
"""

from __future__ import annotations

import functools

import pytest
import torch
from tensordict import TensorDict

from easrl.agents.her import HindsightRelabeller
from easrl.agents.relabel import ReplayRelabelling
from easrl.envs import (
    goal_success_fn,
    goal_terminates,
    goal_value_bounds,
    make_env,
    make_expert,
    relabel_reward_fn,
)
from easrl.envs.fetch import fetch_compute_reward


def _reference_relabel(reward_fn, k, reward_mode, gamma, generator, episode):
    """HindsightRelabeller.relabel_episode before termination was handled (Fetch's path)."""
    T = episode.shape[0]
    idx = torch.arange(T).repeat(k)
    u = torch.rand(idx.shape, generator=generator)
    future = idx + (u * (T - idx)).long().clamp(max=T - 1 - idx)
    out = episode[idx].clone()
    goal = episode.get(("next", "achieved_goal"))[future]
    out.set("desired_goal", goal.clone())
    out.set(("next", "desired_goal"), goal.clone())
    stacks = out.get(("next", "chunk", "achieved_goal"), None)
    if stacks is None:
        reward = reward_fn(out.get(("next", "achieved_goal")), goal).unsqueeze(-1)
    else:
        L = stacks.shape[-2]
        lengths = out.get(("next", "chunk_length")).reshape(-1, 1)
        steps = torch.arange(L)
        valid = (steps < lengths).to(stacks.dtype)
        per_step = reward_fn(stacks, goal.unsqueeze(-2).expand_as(stacks))
        weights = valid
        if reward_mode == "discounted":
            weights = valid * gamma ** steps.to(stacks.dtype)
        reward = (per_step * weights).sum(-1, keepdim=True)
    out.set(("next", "reward"), reward.to(out.get(("next", "reward")).dtype))
    return out


def _episode(T, G, L=None, seed=0, scale=0.05):
    """A random-walk episode: achieved goals drift by ``scale`` per step (per chunk step)."""
    gen = torch.Generator().manual_seed(seed)
    n = T * (L or 1)
    path = (torch.randn(n + 1, G, generator=gen) * scale).cumsum(0)
    flags = torch.zeros(T, 1, dtype=torch.bool)
    last = torch.arange(T)[:, None] == T - 1
    td = {
        "observation": torch.randn(T, 4, generator=gen),
        "achieved_goal": path[: n : (L or 1)],
        "desired_goal": torch.full((T, G), 9.0),
        ("next", "desired_goal"): torch.full((T, G), 9.0),
        ("next", "reward"): torch.zeros(T, 1),
        ("next", "terminated"): flags.clone(),
        ("next", "truncated"): last,
        ("next", "done"): last.clone(),
    }
    if L is None:
        td[("next", "achieved_goal")] = path[1 : n + 1]
    else:
        lengths = torch.randint(1, L + 1, (T, 1), generator=gen)
        stacks = path[1:].reshape(T, L, G).clone()
        mask = torch.arange(L)[None] < lengths
        stacks[~mask] = 0.0  # the transform's stacks hold zeros after the stop
        td[("next", "chunk", "achieved_goal")] = stacks
        td[("next", "chunk_length")] = lengths
        td[("next", "chunk_discount")] = 0.9 ** lengths.float()
        td[("next", "chunk", "mask")] = mask
        td[("next", "achieved_goal")] = stacks[torch.arange(T), lengths[:, 0] - 1]
    return TensorDict(td, [T])


def _assert_same(a, b):
    assert set(a.keys(True, True)) == set(b.keys(True, True))
    for key in a.keys(True, True):
        x, y = a.get(key), b.get(key)
        assert x.dtype == y.dtype and torch.equal(x, y), key


@pytest.mark.parametrize("L", [None, 4])
@pytest.mark.parametrize("mode", ["sum", "discounted"])
def test_fetch_relabelling_is_unchanged(L, mode):
    """Fetch never terminates: the same tensors as before, bit for bit, flags untouched."""
    assert not goal_terminates("FetchPickAndPlace")
    episode = _episode(30, 3, L)
    reward_fn = relabel_reward_fn("FetchPickAndPlace", sparse=True)
    assert reward_fn.terminal_success is None
    her = HindsightRelabeller(
        reward_fn, k=4, reward_mode=mode, gamma=0.98, generator=torch.Generator().manual_seed(5)
    )
    assert not her.terminates
    got = her.relabel_episode(episode)
    plain = functools.partial(fetch_compute_reward, "FetchPickAndPlace-v4", reward_type="sparse")
    want = _reference_relabel(plain, 4, mode, 0.98, torch.Generator().manual_seed(5), episode)
    _assert_same(got, want)
    assert not got.get(("next", "terminated")).any()
    assert (got.get(("next", "reward")) < 0).any()  # some copies miss their goal


def test_point_maze_primitive_copies_terminate_at_their_success():
    assert goal_terminates("PointMaze-Medium")
    episode = _episode(40, 2, scale=0.2)
    her = HindsightRelabeller(
        relabel_reward_fn("PointMaze-Medium"), k=4, generator=torch.Generator().manual_seed(1)
    )
    assert her.terminates
    out = her.relabel_episode(episode)
    success = goal_success_fn("PointMaze-Medium")(
        out.get(("next", "achieved_goal")), out.get("desired_goal")
    )
    terminated = out.get(("next", "terminated"))
    assert terminated.shape == (160, 1) and terminated.dtype == torch.bool
    assert torch.equal(terminated[:, 0], success)
    assert torch.equal(out.get(("next", "reward"))[:, 0], success.float())
    assert 0 < int(success.sum()) < 160  # both kinds of copies occur
    done = out.get(("next", "done"))
    assert torch.equal(done, terminated | out.get(("next", "truncated")))


@pytest.mark.parametrize("mode", ["sum", "discounted"])
def test_point_maze_macro_copies_end_at_their_first_successful_step(mode):
    """A macro copy terminates if any executed step reaches the new goal; its reward counts
    the steps up to the first such step, as the transform would have stopped the chunk there."""
    gamma, L = 0.9, 6
    episode = _episode(25, 2, L, seed=3, scale=0.15)
    her = HindsightRelabeller(
        relabel_reward_fn("PointMaze-Large"),
        k=4,
        reward_mode=mode,
        gamma=gamma,
        generator=torch.Generator().manual_seed(2),
    )
    out = her.relabel_episode(episode)
    stacks = out.get(("next", "chunk", "achieved_goal"))
    recorded = episode.get(("next", "chunk_length"))[:, 0].repeat(4)  # copies: k x T, in order
    lengths = out.get(("next", "chunk_length"))[:, 0]
    goal = out.get("desired_goal")
    success = goal_success_fn("PointMaze-Large")
    for i in range(out.shape[0]):
        hits = [j for j in range(int(recorded[i])) if bool(success(stacks[i, j], goal[i]))]
        want_reward = 0.0 if not hits else (gamma ** hits[0] if mode == "discounted" else 1.0)
        assert bool(out.get(("next", "terminated"))[i]) == bool(hits)
        assert float(out.get(("next", "reward"))[i]) == pytest.approx(want_reward)
        # the executed length, its discount and the mask stop at the first successful step
        want_length = hits[0] + 1 if hits else int(recorded[i])
        assert int(lengths[i]) == want_length
        assert float(out.get(("next", "chunk_discount"))[i]) == pytest.approx(gamma**want_length)
        assert out.get(("next", "chunk", "mask"))[i].tolist() == [j < want_length for j in range(L)]
    assert (lengths < recorded).any()  # some copies end before their macro did
    # the copy whose goal is its own final achieved goal always terminates
    own = (goal == out.get(("next", "achieved_goal"))).all(-1)  # (next obs stay the last)
    assert own.any() and out.get(("next", "terminated"))[own].all()
    # sparse 0/1 with termination: every relabelled return lies in [0, 1]
    low, high = goal_value_bounds("PointMaze-Large", gamma)
    assert (low, high) == (0.0, 1.0)
    assert (out.get(("next", "reward")) <= high).all()


def test_without_termination_a_macro_copy_sums_every_hit():
    """The same data with PointMaze's reward but no termination rule: all hits count (the old
    behaviour, and what a continuing task would want)."""
    ep = TensorDict(
        {
            ("next", "chunk", "achieved_goal"): torch.tensor([[[5.0, 0], [0, 0], [0.1, 0]]]),
            ("next", "chunk_length"): torch.tensor([[3]]),
        },
        [1],
    )
    reward = relabel_reward_fn("PointMaze-Medium").reward
    plain = HindsightRelabeller(reward, reward_mode="sum")
    assert not plain.terminates and plain.chunk_reward(ep, torch.zeros(1, 2)).item() == 2.0
    ends = HindsightRelabeller(
        reward, reward_mode="sum", success_fn=goal_success_fn("PointMaze-Medium")
    )
    assert ends.chunk_reward(ep, torch.zeros(1, 2)).item() == 1.0


def test_dense_point_maze_keeps_the_wide_bound():
    assert goal_value_bounds("PointMaze-Medium", 0.99, sparse=False) == pytest.approx((0.0, 100.0))


def test_relabelled_copies_of_a_real_point_maze_episode():
    """An expert episode on PointMaze-Medium (primitive actions) through ReplayRelabelling:
    the original keeps the env's flags (terminated at its own goal), copies follow theirs."""
    env = make_env("PointMaze-Medium", seed=4)
    expert = make_expert("PointMaze-Medium", env=env)
    batch = env.rollout(400, expert, break_when_any_done=True)
    assert bool(batch.get(("next", "terminated"))[-1])  # the expert reaches its goal
    relabel = ReplayRelabelling(
        her=HindsightRelabeller(
            relabel_reward_fn("PointMaze-Medium"), k=4, generator=torch.Generator().manual_seed(0)
        )
    )
    parts = relabel(batch)
    assert len(parts) == 2
    original, copies = parts
    assert torch.equal(original.get(("next", "terminated")), batch.get(("next", "terminated")))
    success = goal_success_fn("PointMaze-Medium")(
        copies.get(("next", "achieved_goal")), copies.get(("next", "desired_goal"))
    )
    assert torch.equal(copies.get(("next", "terminated"))[:, 0], success)
    assert torch.equal(copies.get(("next", "reward"))[:, 0], success.float())
    assert torch.equal(copies.get(("next", "done"))[:, 0], success)  # never truncated here
    env.close()


def test_macro_copies_and_their_sub_macro_pieces_pay_only_at_their_end():
    """Real PointMaze macro transitions (an action-repeat decoder, stacked achieved goals)
    through HER then sub-macro pieces: every stored transition, original, copy or piece,
    is rewarded exactly when it terminates, at its last step (``gamma**(k - 1)``), as the env
    itself pays a chunk that stops at the goal."""
    from torchrl.envs import TransformedEnv

    from easrl.agents.sub_macro import SubMacroRelabeller
    from easrl.decoders.simple import ActionRepeatDecoder
    from easrl.transform import LatentActionTransform

    gamma = 0.9
    dec = ActionRepeatDecoder(action_dim=2, max_repeat=8)
    env = TransformedEnv(
        make_env("PointMaze-Medium", max_episode_steps=120),
        LatentActionTransform(
            dec,
            reward_mode="discounted",
            gamma=gamma,
            stack_steps=True,
            stack_keys=["achieved_goal"],
        ),
    )
    env.set_seed(0)
    gen = torch.Generator().manual_seed(0)
    spec = env.action_spec

    def policy(td):
        td.set("action", spec.rand().uniform_(-1, 1, generator=gen) * 3)
        return td

    batch = env.rollout(200, policy, break_when_any_done=False)
    env.close()
    reward_fn = relabel_reward_fn("PointMaze-Medium")
    relabel = ReplayRelabelling(
        her=HindsightRelabeller(
            reward_fn, k=4, reward_mode="discounted", gamma=gamma,
            generator=torch.Generator().manual_seed(1),
        ),
        sub_macro=SubMacroRelabeller(
            dec, samples=4, gamma=gamma, reward_mode="discounted", reward_fn=reward_fn,
            generator=torch.Generator().manual_seed(2),
        ),
    )  # fmt: skip
    parts = relabel(batch) + relabel.flush()
    assert len(parts) >= 3  # the batch, copies, pieces
    stored = torch.cat([p.select(("next", "reward"), ("next", "terminated"),
                                 ("next", "chunk_length")) for p in parts], 0)  # fmt: skip
    reward = stored.get(("next", "reward"))[:, 0]
    terminated = stored.get(("next", "terminated"))[:, 0]
    k = stored.get(("next", "chunk_length"))[:, 0].float()
    assert terminated.sum() > 10 and (~terminated).sum() > 10
    torch.testing.assert_close(reward[terminated], gamma ** (k[terminated] - 1))
    assert (reward[~terminated] == 0).all()
