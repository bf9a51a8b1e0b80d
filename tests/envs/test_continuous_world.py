"""ContinuousWorldEnv: specs, batching, seeding, partial resets/steps, chunks, rewards."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from easrl.envs.continuous_world import VARIANTS, ContinuousWorldEnv
from easrl.errors import UnknownEnvError


def _env(variant: str = "DownAndUp", n: int = 8, seed: int = 0, **kw) -> ContinuousWorldEnv:
    env = ContinuousWorldEnv(variant, batch_size=[n], **kw)
    env.set_seed(seed)
    return env


@pytest.mark.parametrize("variant", VARIANTS)
def test_check_env_specs(variant: str) -> None:
    check_env_specs(_env(variant, 4))
    check_env_specs(_env(variant, 1, sparse=True))


def test_keys_shapes_dtypes() -> None:
    env = _env(n=5)
    td = env.rollout(3, break_when_any_done=False)
    assert td.batch_size == torch.Size([5, 3])
    assert td["next", "observation"].shape == (5, 3, 6)
    assert td["next", "observation"].dtype == torch.float32
    assert td["next", "achieved_goal"].shape == (5, 3, 2)
    assert td["next", "desired_goal"].shape == (5, 3, 2)
    assert td["next", "reward"].shape == (5, 3, 1)
    assert td["next", "reward"].dtype == torch.float32
    for key in ("done", "terminated", "truncated"):
        assert td["next", key].shape == (5, 3, 1)
        assert td["next", key].dtype == torch.bool
    obs = td["next", "observation"]
    assert torch.equal(obs[..., :2], td["next", "achieved_goal"])
    assert torch.equal(obs[..., 4:], td["next", "desired_goal"])


def test_seeding_reproducible_and_seed_dependent() -> None:
    runs = []
    for seed in (3, 3, 4):
        env = _env("WallGap", 6, seed)
        torch.manual_seed(0)  # the random policy draws from torch's RNG
        runs.append(env.rollout(50, break_when_any_done=False))
    assert torch.equal(runs[0]["next", "observation"], runs[1]["next", "observation"])
    assert torch.equal(runs[0]["next", "reward"], runs[1]["next", "reward"])
    assert not torch.equal(runs[0]["observation"][:, 0], runs[2]["observation"][:, 0])


def test_batched_equals_single_envs_same_seed() -> None:
    """World i of a batched env == a single env with world_offset=i and the same seed."""
    n, steps = 4, 120
    actions = torch.rand(n, steps, 2, generator=torch.Generator().manual_seed(1)) * 2 - 1
    batched = _env("DownAndUp", n, seed=11, max_episode_steps=50)
    singles = [
        _env("DownAndUp", 1, seed=11, max_episode_steps=50, world_offset=i) for i in range(n)
    ]
    td_b = batched.reset()
    td_s = [s.reset() for s in singles]
    for t in range(steps):
        td_b["action"] = actions[:, t]
        out_b, td_b = batched.step_and_maybe_reset(td_b)
        for i, single in enumerate(singles):
            td_s[i]["action"] = actions[i : i + 1, t]
            out_s, td_s[i] = single.step_and_maybe_reset(td_s[i])
            for key in ("observation", "reward", "done", "terminated", "truncated"):
                assert torch.equal(out_b["next", key][i], out_s["next", key][0]), (t, i, key)


def test_batched_equals_single_envs_same_start_states() -> None:
    n = 5
    batched = _env("WallGap", n)
    start = batched.reset()
    pos, goal = start["achieved_goal"], start["desired_goal"]
    actions = torch.rand(n, 80, 2, generator=torch.Generator().manual_seed(2)) * 2 - 1
    batched.reset_to(pos, goal)
    singles = [_env("WallGap", 1) for _ in range(n)]
    for i, s in enumerate(singles):
        s.reset_to(pos[i : i + 1], goal[i : i + 1])
    for t in range(80):
        out_b = batched.step(TensorDict(action=actions[:, t], batch_size=[n]))["next"]
        for i, s in enumerate(singles):
            out_s = s.step(TensorDict(action=actions[i : i + 1, t], batch_size=[1]))["next"]
            assert torch.equal(out_b["observation"][i], out_s["observation"][0])
            assert torch.equal(out_b["reward"][i], out_s["reward"][0])


def test_partial_reset() -> None:
    env = _env(n=4)
    td = env.reset()
    td["action"] = torch.ones(4, 2)
    td = env.step(td)["next"]
    before = td["observation"].clone()
    td["_reset"] = torch.tensor([[True], [False], [True], [False]])
    out = env.reset(td)
    obs = out["observation"]
    assert torch.equal(obs[1], before[1]) and torch.equal(obs[3], before[3])
    assert not torch.equal(obs[0], before[0])
    assert (obs[[0, 2], 2:4] == 0).all()  # reset worlds start at rest
    assert not out["done"].any()


def test_partial_step_mask() -> None:
    env = _env(n=4)
    td = env.reset()
    start = td["observation"].clone()
    td["action"] = torch.ones(4, 2)
    td["_step"] = torch.tensor([True, False, True, False])
    nxt = env.step(td)["next"]
    assert torch.equal(nxt["observation"][1], start[1])
    assert torch.equal(nxt["observation"][3], start[3])
    assert not torch.equal(nxt["observation"][0], start[0])
    assert (nxt["reward"][[1, 3]] == 0).all()
    assert (nxt["reward"][[0, 2]] < 0).all()
    assert not nxt["done"][[1, 3]].any()
    # masked-out worlds' step counters do not advance: truncation comes later for them
    env2 = _env(n=2, max_episode_steps=3)
    td = env2.reset()
    for t in range(3):
        td["action"] = torch.zeros(2, 2)
        td["_step"] = torch.tensor([True, t > 0])
        td = env2.step(td)["next"].clone()
    assert td["truncated"].squeeze(-1).tolist() == [True, False]


def test_all_masked_step_keeps_state() -> None:
    env = _env(n=2)
    start = env.reset()
    out = env.step(
        TensorDict(action=torch.ones(2, 2), _step=torch.zeros(2, dtype=torch.bool), batch_size=[2])
    )["next"]
    assert torch.equal(out["observation"], start["observation"])
    assert (out["reward"] == 0).all() and not out["done"].any()


def test_rollout_break_when_all_done_uses_partial_steps() -> None:
    env = _env(n=3, max_episode_steps=20)
    td = env.rollout(30, break_when_any_done=False, break_when_all_done=True)
    assert td.shape[1] == 20
    assert td["next", "truncated"][:, -1].all()


def _goal_state(env: ContinuousWorldEnv) -> tuple[torch.Tensor, torch.Tensor]:
    n = env.num_worlds
    pos = torch.tensor([[0.0, 0.0]]).expand(n, 2)
    goal = torch.tensor([[0.23, 0.0]]).expand(n, 2)
    return pos, goal


def test_reward_and_termination() -> None:
    for sparse in (False, True):
        env = _env(n=1, sparse=sparse)
        pos, goal = _goal_state(env)
        env.reset_to(pos, goal, velocity=torch.tensor([[0.5, 0.0]]))
        rewards, terms = [], []
        for _ in range(3):
            out = env.step(
                TensorDict(action=torch.ones(1, 2) * torch.tensor([1.0, 0.0]), batch_size=[1])
            )["next"]
            rewards.append(out["reward"].item())
            terms.append(out["terminated"].item())
            dist = (out["achieved_goal"] - out["desired_goal"]).norm().item()
            expected = (200.0 if dist <= env.physics.goal_radius else 0.0) - (
                0.0 if sparse else dist
            )
            assert rewards[-1] == pytest.approx(expected, abs=1e-5)
            if terms[-1]:
                break
        assert terms[-1] and rewards[-1] > 199
        assert not out["truncated"].item() and out["done"].item()


def test_time_penalty_costs_every_step_the_same() -> None:
    """``time_penalty=c`` lowers every step's reward by exactly ``c``; nothing else moves."""
    plain, penalised = _env(n=4, sparse=True), _env(n=4, sparse=True, time_penalty=0.5)
    actions = torch.rand(15, 4, 2, generator=torch.Generator().manual_seed(0)) * 2 - 1

    def rollout(env):
        steps = iter(actions)
        return env.rollout(
            15, policy=lambda td: td.set("action", next(steps)), break_when_any_done=False
        )

    a, b = rollout(plain), rollout(penalised)
    assert torch.equal(a["next", "observation"], b["next", "observation"])
    assert torch.allclose(b["next", "reward"], a["next", "reward"] - 0.5)
    reward, _ = penalised.compute_reward(b["next", "achieved_goal"], b["next", "desired_goal"])
    assert torch.equal(reward, b["next", "reward"])
    # the macro-action path (what EASRL runs execute) pays it on executed steps only
    plain, penalised = _env(n=4, sparse=True), _env(n=4, sparse=True, time_penalty=0.5)
    lengths = torch.tensor([6, 0, 3, 6])
    chunk = actions[:6].transpose(0, 1)
    a, b = (env.step_chunk(env.reset(), chunk, lengths) for env in (plain, penalised))
    assert not a["terminated"].any()  # no goal bonus in the way
    executed = (torch.arange(6) < lengths.unsqueeze(-1)).reshape(a["chunk_rewards"].shape)
    assert torch.allclose(b["chunk_rewards"], a["chunk_rewards"] - 0.5 * executed)
    assert "time_penalty=0.5" in repr(penalised)
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="time_penalty"):
            ContinuousWorldEnv("DownOnly", batch_size=[1], time_penalty=bad)


def test_truncation() -> None:
    env = _env(n=2, max_episode_steps=7)
    td = env.rollout(
        7, policy=lambda td: td.set("action", torch.zeros(2, 2)), break_when_any_done=False
    )
    assert not td["next", "done"][:, :6].any()
    assert td["next", "truncated"][:, 6].all() and not td["next", "terminated"].any()


def test_physics_box_and_speed_limit() -> None:
    env = _env(n=1)
    env.reset_to(torch.tensor([[0.95, 0.0]]), torch.tensor([[-0.8, 0.9]]))
    for _ in range(30):
        out = env.step(TensorDict(action=torch.tensor([[1.0, 0.0]]), batch_size=[1]))["next"]
        obs = out["observation"][0]
        assert obs[0] <= env.physics.box_size
        assert obs[2:4].abs().max() <= env.physics.max_speed + 1e-6
    assert obs[0] == env.physics.box_size and obs[2] == 0  # pressed against the wall


def test_wallgap_wall_blocks_and_gap_lets_through() -> None:
    env = _env("WallGap", n=2)
    pos = torch.tensor([[-0.3, 0.5], [-0.3, -0.8]])  # above the gap / at the gap
    env.reset_to(pos, torch.tensor([[0.8, 0.9], [0.8, 0.9]]))
    for _ in range(40):
        out = env.step(TensorDict(action=torch.tensor([[1.0, 0.0]] * 2), batch_size=[2]))
    x = out["next", "achieved_goal"][:, 0]
    assert x[0] <= -env.physics.wall_half_thickness + 1e-6  # blocked by the wall
    assert x[1] > env.physics.wall_half_thickness  # went through the gap
    # inside the gap, its upper edge is a wall too
    env.reset_to(torch.tensor([[0.0, -0.8], [0.0, -0.8]]), torch.tensor([[0.8, 0.9]] * 2))
    for _ in range(20):
        out = env.step(TensorDict(action=torch.tensor([[0.0, 1.0]] * 2), batch_size=[2]))
    assert torch.allclose(out["next", "achieved_goal"][:, 1], torch.tensor(env.physics.gap_high))
    assert (out["next", "observation"][:, 3] == 0).all()


def _step_by_step(env, actions, lengths):
    n, big_l = actions.shape[:2]
    rewards = torch.zeros(n, big_l, 1)
    executed = torch.zeros(n, dtype=torch.int64)
    stopped = torch.zeros(n, dtype=torch.bool)
    last = None
    obs_stack = torch.zeros(n, big_l, 6)
    for t in range(big_l):
        mask = (lengths > t) & ~stopped
        td = TensorDict(action=actions[:, t], _step=mask, batch_size=[n])
        out = env.step(td)["next"]
        rewards[:, t] = out["reward"]
        obs_stack[:, t] = torch.where(mask[:, None], out["observation"], 0.0)
        executed += mask
        stopped |= out["done"].squeeze(-1)
        if last is None:
            last = out.clone()
        else:
            for key in ("observation", "done", "terminated", "truncated"):
                last[key] = torch.where(mask[:, None], out[key], last[key])
    return rewards, executed, last, obs_stack


def test_step_chunk_equals_step_by_step() -> None:
    n, big_l = 6, 30
    g = torch.Generator().manual_seed(5)
    actions = torch.rand(n, big_l, 2, generator=g) * 2 - 1
    actions[0] = torch.tensor([1.0, 0.0])  # drives world 0 into its goal (set below)
    lengths = torch.tensor([30, 0, 7, 30, 12, 30])
    env_a = _env("DownAndUp", n, seed=9, max_episode_steps=20)
    env_b = _env("DownAndUp", n, seed=9, max_episode_steps=20)
    start = env_a.reset()
    pos, goal = start["achieved_goal"].clone(), start["desired_goal"].clone()
    goal[0] = pos[0] + torch.tensor([0.3, 0.0])  # early termination inside the chunk
    for env in (env_a, env_b):
        env.reset_to(pos, goal)
    out = env_a.step_chunk(None, actions, lengths, return_stacks=True)
    rewards, executed, last, obs_stack = _step_by_step(env_b, actions, lengths)
    assert torch.equal(out["chunk_rewards"], rewards)
    assert torch.equal(out["chunk_length"], executed)
    assert out["chunk_length"][0] < 20 and out["terminated"][0].item()  # stopped at goal
    assert out["chunk_length"][1] == 0
    assert torch.equal(out["observation"][1, :2], pos[1])  # did not move
    assert out["chunk_length"][3] == 20 and out["truncated"][3].item()  # truncated
    for key in ("done", "terminated", "truncated"):
        assert torch.equal(out[key][executed > 0], last[key][executed > 0]), key
        assert not out[key][executed == 0].any()
    assert torch.equal(out["observation"][executed > 0], last["observation"][executed > 0])
    assert torch.equal(out["chunk", "observation"], obs_stack)
    assert torch.equal(out["chunk", "achieved_goal"], obs_stack[..., :2])
    # the env state after the chunk equals the state after the single steps
    assert (env_a.get_state().exclude("episode") == env_b.get_state().exclude("episode")).all()


def test_step_chunk_honours_step_mask_and_bad_input() -> None:
    env = _env(n=3)
    start = env.reset()
    mask = TensorDict(_step=torch.tensor([True, False, True]), batch_size=[3])
    out = env.step_chunk(mask, torch.ones(3, 4, 2), torch.full((3,), 4))
    assert out["chunk_length"].tolist() == [4, 0, 4]
    assert torch.equal(out["observation"][1], start["observation"][1])
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step_chunk(None, torch.ones(3, 4), torch.full((3,), 4))
    with pytest.raises(ValueError, match="lengths must lie"):
        env.step_chunk(None, torch.ones(3, 4, 2), torch.full((3,), 5))
    with pytest.raises(TypeError, match="integer"):
        env.step_chunk(None, torch.ones(3, 4, 2), torch.full((3,), 4.0))


def test_render() -> None:
    env = _env("WallGap", n=2)
    env.reset()
    img = env.render()
    assert img.shape == (128, 128, 3) and img.dtype == np.uint8
    assert (img == (110, 110, 110)).all(-1).any()  # the wall is drawn
    assert (img == (60, 190, 80)).all(-1).any()  # the goal
    assert (img == (40, 80, 220)).all(-1).any()  # the agent
    assert env.render(index=None, size=32).shape == (2, 32, 32, 3)


def test_bad_input() -> None:
    with pytest.raises(UnknownEnvError, match="DownAndUp, DownOnly"):
        ContinuousWorldEnv("Downonly", batch_size=[2])
    with pytest.raises(KeyError):
        ContinuousWorldEnv("Nope")
    with pytest.raises(TypeError, match="valid ones"):
        ContinuousWorldEnv("DownOnly", batch_size=[2], frction=0.1)
    env = _env(n=2)
    env.reset()
    with pytest.raises(ValueError, match="action must have shape"):
        env.step(TensorDict(action=torch.zeros(2, 3), batch_size=[2]))
    with pytest.raises(ValueError, match="batch_size"):
        ContinuousWorldEnv("DownOnly", batch_size=[2, 2])
    with pytest.raises(TypeError, match="float"):
        env.step(TensorDict(action=torch.zeros(2, 2, dtype=torch.bool), batch_size=[2]))
    with pytest.raises(ValueError, match="thick"):
        ContinuousWorldEnv("WallGap", max_speed=2.0)
    with pytest.raises(ValueError, match="damping"):
        ContinuousWorldEnv("DownOnly", damping=20.0)
    # float64 actions are accepted and the state stays float32
    out = env.step(TensorDict(action=torch.ones(2, 2, dtype=torch.float64), batch_size=[2]))
    assert out["next", "observation"].dtype == torch.float32


def test_collector_with_transforms_and_partial_resets() -> None:
    """A TorchRL collector over a TransformedEnv auto-resets finished worlds correctly."""
    from torchrl.collectors import Collector
    from torchrl.envs import TransformedEnv
    from torchrl.envs.transforms import Compose, InitTracker, RewardSum, StepCounter

    env = TransformedEnv(
        _env("DownOnly", 4, max_episode_steps=15),
        Compose(StepCounter(), InitTracker(), RewardSum()),
    )
    collector = Collector(env, None, frames_per_batch=4 * 40, total_frames=4 * 40)
    batch = next(iter(collector))
    collector.shutdown()
    assert batch.shape == (4, 40)
    steps = batch["next", "step_count"].squeeze(-1)
    assert steps.max() == 15  # truncation at the limit, then a fresh episode
    assert batch["next", "truncated"].squeeze(-1).sum(1).ge(2).all()
    is_init = batch["is_init"].squeeze(-1)
    assert is_init[:, 0].all() and is_init[:, 15].all() and not is_init[:, 1:15].any()
    obs = batch["observation"]
    assert (obs[:, 15, 2:4] == 0).all()  # new episodes start at rest


def test_benchmark_script_smoke(capsys) -> None:
    from omegaconf import OmegaConf

    from benchmarks import env as bench_env

    options = OmegaConf.load(Path(__file__).resolve().parents[2] / "conf" / "benchmark.yaml").env
    options.update(fetch=False, sizes=[1, 8], chunk=5)
    rows = bench_env.main(options, quick=True)
    assert len(rows) == 6 and all(r["steps_per_s"] > 0 for r in rows)
    out = capsys.readouterr().out
    assert "step_chunk (L=5)" in out and "| N |" in out


def _tree_outputs(root: Path) -> set[Path]:
    return set((root / "outputs" / "benchmark").glob("*")) | set(Path.cwd().glob("outputs/*/*"))


def test_benchmark_cli_takes_the_suite_as_a_bare_word(tmp_path) -> None:
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    script = root / "scripts" / "benchmark.py"
    before = _tree_outputs(root)
    out = subprocess.run(
        [sys.executable, str(script), "nope"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,  # where a Hydra run folder would go
    )
    assert out.returncode != 0 and "unknown benchmark 'nope'" in out.stderr
    help_text = subprocess.run(
        [sys.executable, str(script), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    ).stdout
    assert "python scripts/benchmark.py training" in help_text
    assert _tree_outputs(root) == before  # nothing written into the working tree
    assert list(tmp_path.iterdir()) == []  # nor where it ran: no run folder, no log file


@pytest.mark.parametrize("variant", VARIANTS)
def test_start_and_goal_distributions(variant: str) -> None:
    env = _env(variant, n=400, seed=1)
    td = env.reset()
    start, goal = td["achieved_goal"], td["desired_goal"]
    ph = env.physics
    corner = ph.box_size - ph.corner_inset
    assert ((start.abs() - corner).abs() <= ph.start_jitter + 1e-6).all()
    assert ((goal[:, 0].abs() - corner).abs() <= ph.goal_jitter_x + 1e-6).all()
    goal_y = ph.box_size - ph.goal_wall_gap
    assert ((goal[:, 1].abs() - goal_y).abs() <= ph.goal_jitter_y + 1e-6).all()
    assert (torch.sign(start[:, 0]) == -torch.sign(goal[:, 0])).all()  # opposite sides
    if variant == "WallGap":
        assert (start[:, 1] > 0).all() and (goal[:, 1] > 0).all()  # both at the top
    else:
        assert (torch.sign(start[:, 1]) == -torch.sign(goal[:, 1])).all()
    if variant in ("DownOnly", "PushedDownOnly", "WallGap"):
        assert (start[:, 1] > 0).all()
    else:  # all four corners
        corners = {tuple(c) for c in torch.sign(start).int().tolist()}
        assert len(corners) == 4
    frac_left = (start[:, 0] < 0).float().mean().item()
    assert 0.4 < frac_left < 0.6
    assert start.unique(dim=0).shape[0] == 400  # jitter: all starts differ
    # new episodes draw new starts; the k-th episode of a world is the same after re-seeding
    second = env.reset()["achieved_goal"]
    assert not torch.equal(second, start)
    env.set_seed(1)
    assert torch.equal(env.reset()["achieved_goal"], start)


def test_to_device_keeps_working() -> None:
    env = _env("WallGap", n=2)
    assert env.to("cpu") is env
    td = env.rollout(5, break_when_any_done=False)
    assert td["next", "observation"].device == torch.device("cpu")


def test_compute_reward_matches_steps() -> None:
    for sparse in (False, True):
        env = _env("DownAndUp", n=8, sparse=sparse)
        td = env.rollout(60, break_when_any_done=False)
        reward, terminated = env.compute_reward(
            td["next", "achieved_goal"], td["next", "desired_goal"]
        )
        assert torch.equal(reward, td["next", "reward"])
        assert torch.equal(terminated, td["next", "terminated"])


@pytest.mark.parametrize("fraction", [0.15, 0.5])
def test_goal_fraction_puts_the_goal_on_the_way_to_the_corner(fraction: float) -> None:
    """The same seed draws the same start and corner goal; ``goal_fraction`` moves the goal
    that share of the way from the start toward it."""
    full = ContinuousWorldEnv("DownAndUp", batch_size=[64])
    near = ContinuousWorldEnv("DownAndUp", batch_size=[64], goal_fraction=fraction)
    full.set_seed(3)
    near.set_seed(3)
    a, b = full.reset(), near.reset()
    start = a["achieved_goal"]
    assert torch.equal(start, b["achieved_goal"])
    expected = start + fraction * (a["desired_goal"] - start)
    assert torch.allclose(b["desired_goal"], expected, atol=1e-6)
    ratio = (b["desired_goal"] - start).norm(dim=-1) / (a["desired_goal"] - start).norm(dim=-1)
    assert torch.allclose(ratio, torch.full_like(ratio, fraction), atol=1e-5)


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.5])
def test_goal_fraction_out_of_range_is_named(bad: float) -> None:
    with pytest.raises(ValueError, match=r"goal_fraction must lie in \(0, 1\]"):
        ContinuousWorldEnv("DownAndUp", batch_size=[2], goal_fraction=bad)
