"""Demo replay: demo windows as exact critic transitions, their mix into SAC batches, refusals."""

import functools

import pytest
import torch
from config_helpers import sac_config
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, ReplayBuffer

from easrl.agents.demo_replay import DemoReplay, demo_transitions
from easrl.config import ActionSpaceConfig, DemosConfig, EnvConfig, TrainConfig
from easrl.config_validation import validate
from easrl.decoders.build import ensure_demos
from easrl.decoders.simple import RawChunkDecoder
from easrl.envs.fetch import fetch_compute_reward
from easrl.errors import SpecMismatchError
from easrl.train.demo_builders import make_demo_replay

GAMMA = 0.9


@pytest.fixture(scope="module")
def reach_demos(tmp_path_factory):
    """Three real FetchReach expert demos (MuJoCo), cached in a temporary artifacts folder."""
    demos, _ = ensure_demos(
        "FetchReach", 3, 0, tmp_path_factory.mktemp("artifacts"), progress=False
    )
    return demos


def _reward_fn():
    return functools.partial(fetch_compute_reward, "FetchReach-v4", reward_type="sparse")


def test_demo_windows_are_the_demos_own_macro_transitions(reach_demos):
    td = reach_demos.td
    steps = td.shape[0]
    out = demo_transitions(td, _reward_fn(), [2, 5], max_length=8, latent_dim=3,
                           windows_per_step=2, her_k=2, gamma=GAMMA,
                           generator=torch.Generator().manual_seed(0))  # fmt: skip
    assert out.shape[0] == steps * 2 * 3
    episode = td.get("episode")
    lengths = torch.tensor(reach_demos.episode_lengths)
    starts = torch.cat([torch.zeros(1, dtype=torch.long), lengths.cumsum(0)[:-1]])
    own = out[: steps * 2]  # the demo's own goals come first
    for row in range(0, own.shape[0], 7):
        t = row % steps
        k = int(own[row]["next", "chunk_length"])
        assert k in (2, 5) or t + k == int(starts[episode[t]] + lengths[episode[t]])
        last = t + k - 1
        assert episode[last] == episode[t]  # a window never crosses into the next demo
        assert torch.equal(own[row]["observation"], td["observation"][t])
        assert torch.equal(own[row]["next", "observation"], td["next", "observation"][last])
        # the critic's features: the window's summed actions and k / L_max
        summed = td["action"][t : last + 1].sum(0)
        assert torch.allclose(own[row]["macro_features"][:4], summed, atol=1e-5)
        assert own[row]["macro_features"][4] == pytest.approx(k / 8)
        # with the demo's goal the recomputed reward is the recorded one, discounted
        recorded = td["next", "reward"][t : last + 1].flatten()
        expected = (recorded * GAMMA ** torch.arange(k).float()).sum()
        assert float(own[row]["next", "reward"]) == pytest.approx(float(expected), abs=1e-5)
        assert bool(own[row]["next", "done"]) == bool(td["next", "done"][last])
    # hindsight copies: goals achieved later in the same demo, at or after the window's end
    her = out[steps * 2 :]
    for row in range(0, her.shape[0], 11):
        t = row % steps
        last = t + int(her[row]["next", "chunk_length"]) - 1
        end = int(starts[episode[t]] + lengths[episode[t]])
        later = td["next", "achieved_goal"][last:end]
        assert (later == her[row]["desired_goal"]).all(-1).any()
        assert torch.equal(her[row]["desired_goal"], her[row]["next", "desired_goal"])
    # every window of a finished demo that reaches its end is marked done there
    ends = out["next", "done"].flatten()
    assert ends.any() and not ends.all()
    assert not out["next", "terminated"].any()  # Fetch demos end by time limit only


def test_primitive_demo_transitions_are_single_steps_with_the_demo_action(reach_demos):
    td = reach_demos.td
    out = demo_transitions(td, _reward_fn(), None, max_length=1, latent_dim=None, her_k=1)
    assert out.shape[0] == 2 * td.shape[0]
    assert torch.equal(out["action"][: td.shape[0]], td["action"])
    assert torch.equal(out["next", "reward"][: td.shape[0]], td["next", "reward"])
    assert "macro_features" not in out.keys() and ("next", "chunk_length") not in out.keys(True)


def test_demo_replay_fills_its_share_of_every_batch_with_the_online_keys_and_dtypes():
    online = ReplayBuffer(storage=LazyTensorStorage(100))
    online.extend(TensorDict({"x": torch.zeros(100, 2), "y": torch.zeros(100, 1),
                              "n": torch.zeros(100, 1, dtype=torch.long)}, [100]))  # fmt: skip
    demos = TensorDict({"x": torch.ones(5, 2, dtype=torch.float64),
                        "n": torch.ones(5, 1, dtype=torch.int32)}, [5])  # fmt: skip
    replay = DemoReplay(demos, fraction=0.25)
    batch = replay.sample(online, 64)
    assert batch.shape == (64,) and sorted(batch.keys()) == ["from_demo", "n", "x"]
    assert batch["x"].dtype == torch.float32 and batch["n"].dtype == torch.long
    assert int(batch["n"].sum()) == 16 and (batch["n"][-16:] == 1).all()
    assert int(DemoReplay(demos, 0.0).sample(online, 8)["n"].sum()) == 0
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        DemoReplay(demos, 1.0)


def _fetch_cfg(tmp_path, **algo):
    return TrainConfig(
        env=EnvConfig(name="FetchReach", demo_env="FetchReach", position_control=True),
        algo=sac_config(hidden=[8], **algo),
        action_space=ActionSpaceConfig(name="raw_chunk", kind="raw_chunk", chunk_length=3),
        demos=DemosConfig(n_episodes=2),
        artifacts_dir=str(tmp_path),
    )


def test_demo_replay_builds_macro_windows_for_a_macro_critic(tmp_path):
    cfg = _fetch_cfg(tmp_path, demo_fraction=0.5)
    replay = make_demo_replay(cfg, RawChunkDecoder(action_dim=4, chunk_length=3), 10)
    assert replay.fraction == 0.5
    # no recorded cuts: windows as long as the decoder's macros (to each demo's end)
    lengths = replay.transitions["next", "chunk_length"].flatten()
    assert int(lengths.max()) == 3 and int(lengths.min()) == 1
    assert make_demo_replay(_fetch_cfg(tmp_path), None, 10) is None  # off by default


def test_demo_replay_refuses_what_it_cannot_replay(tmp_path):
    decoder = RawChunkDecoder(action_dim=4, chunk_length=3)
    latent = _fetch_cfg(tmp_path, demo_fraction=0.5, critic_input="latent")
    with pytest.raises(SpecMismatchError, match="algo.critic.input=macro"):
        make_demo_replay(latent, decoder, 10)
    with pytest.raises(SpecMismatchError, match="25-d ones; set algo.demos.env=FetchReach"):
        make_demo_replay(_fetch_cfg(tmp_path, demo_fraction=0.5), decoder, 25)
    with pytest.raises(ValueError, match="algo.demos.fraction=1.0 must be >= 0 and < 1"):
        validate(_fetch_cfg(tmp_path, demo_fraction=1.0))
    cw = _fetch_cfg(tmp_path, demo_fraction=0.5)
    cw.env = EnvConfig(name="ContinuousWorld-DownOnly", goal_conditioned=False)
    with pytest.raises(ValueError, match="not a Fetch task; set it to 0"):
        validate(cw)
    elsewhere = _fetch_cfg(tmp_path, demo_fraction=0.5, demo_env="ContinuousWorld-DownOnly")
    with pytest.raises(ValueError, match="algo.demos.env=ContinuousWorld-DownOnly is not a Fetch"):
        validate(elsewhere)


def test_demo_replay_replays_another_tasks_demos_in_the_decoders_segment_lengths(tmp_path):
    """FetchReach under a FetchPush decoder replays FetchReach's own demos (10-d), cut in
    the lengths of the decoder's segments of its FetchPush demos (every 2 steps here)."""
    cfg = _fetch_cfg(tmp_path, demo_fraction=0.5, demo_env="FetchReach")
    cfg.env.demo_env = "FetchPush"
    push, _ = ensure_demos("FetchPush", 2, 0, tmp_path, progress=False)
    decoder = RawChunkDecoder(action_dim=4, chunk_length=3)
    decoder.checkpoint_meta = {
        "cut_points": [list(range(2, int(t), 2)) for t in push.episode_lengths]
    }
    replay = make_demo_replay(cfg, decoder, 10)
    assert replay.transitions["observation"].shape[-1] == 10
    lengths = replay.transitions["next", "chunk_length"].flatten()
    assert int(lengths.max()) == 2  # the segments' length, not the decoder's L_max of 3
    validate(cfg)


def test_windows_of_a_task_ending_at_success_end_at_their_first_success():
    """PointMaze's episodes end at success: a demo window (or a hindsight copy) whose goal is
    reached inside it ends there: terminated, its length, next state and features cut."""
    from easrl.envs import relabel_reward_fn

    T = 6
    ag = torch.tensor([[float(t), 0.0] for t in range(1, T + 1)])  # x = 1 .. 6 after each step
    demos = TensorDict(
        {
            "observation": torch.arange(T).float()[:, None].expand(T, 4).clone(),
            "action": torch.arange(T).float()[:, None].expand(T, 2).clone(),
            "achieved_goal": torch.cat([torch.zeros(1, 2), ag[:-1]]),
            "desired_goal": torch.tensor([[3.0, 0.0]]).expand(T, 2).clone(),
            "episode": torch.zeros(T, dtype=torch.long),
            ("next", "observation"): torch.arange(1, T + 1).float()[:, None].expand(T, 4).clone(),
            ("next", "achieved_goal"): ag,
            ("next", "desired_goal"): torch.tensor([[3.0, 0.0]]).expand(T, 2).clone(),
            ("next", "done"): (torch.arange(T) == T - 1)[:, None],
            ("next", "terminated"): torch.zeros(T, 1, dtype=torch.bool),
            ("next", "truncated"): (torch.arange(T) == T - 1)[:, None],
        },
        [T],
    )
    out = demo_transitions(
        demos,
        relabel_reward_fn("PointMaze-Medium"),
        segment_lengths=[4],
        max_length=5,
        latent_dim=3,
        windows_per_step=1,
        her_k=0,
        gamma=1.0,
        reward_mode="sum",
    )
    first = out[0]  # steps 0..3 reach x = 1, 2, 3, 4: the goal x = 3 at step 2 (0.45 m radius)
    assert int(first["next", "chunk_length"]) == 3
    assert bool(first["next", "terminated"]) and bool(first["next", "done"])
    assert not bool(first["next", "truncated"])
    assert float(first["next", "reward"]) == 1.0  # one step within the radius, then it ends
    assert float(first["next", "observation"][0]) == 3.0  # the state after step 2
    assert float(first["macro_features"][-1]) == pytest.approx(3 / 5)  # its share of L_max
    assert float(first["macro_features"][0]) == 0.0 + 1.0 + 2.0  # summed actions, steps 0-2
    later = out[4]  # from step 4 on the goal is behind: no success, the demo's own flags
    assert not bool(later["next", "terminated"]) and int(later["next", "chunk_length"]) == 2
    assert bool(later["next", "truncated"]) and bool(later["next", "done"])
