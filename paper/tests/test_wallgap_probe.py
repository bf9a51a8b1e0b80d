"""The WallGap probes: rounds of training episodes weighted by what each batch saw."""

from pathlib import Path

from paper.probes.wallgap import collapse, discounted_value, episode_rounds


def _write(run: Path, name: str, rows: list[tuple[int, float]]) -> None:
    path = run / "logs" / "x" / "scalars" / "train" / f"{name}.csv"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("step,value\n" + "".join(f"{s},{v}\n" for s, v in rows))


def test_a_round_weights_each_batch_by_its_episodes(tmp_path):
    """Experiment 1's primitive seed-11 run: 13 of 32 worlds reached the goal early (batches
    at 1.00), 19 were cut at the time limit in one batch (0.00). Per batch the round reads
    1.00 most of the time; per episode it is 13/32."""
    rates = [(45568, 1.0), (46080, 1.0), (48128, 1.0), (50688, 1.0), (51200, 0.0)]
    counts = [(45568, 3.0), (46080, 1.0), (48128, 4.0), (50688, 5.0), (51200, 19.0)]
    _write(tmp_path, "success_rate", rates)
    _write(tmp_path, "episodes", counts)
    [(step, rate)] = episode_rounds(tmp_path)
    assert step == 51200 and abs(rate - 13 / 32) < 1e-9


def test_runs_without_episode_counts_weight_every_batch_once(tmp_path):
    _write(tmp_path, "success_rate", [(i, 1.0 if i % 2 else 0.0) for i in range(64)])
    assert [r for _, r in episode_rounds(tmp_path)] == [0.5, 0.5]


def test_collapse_is_a_fall_below_hold_after_reaching():
    assert collapse([0.2, 0.4, 0.1]) == {
        "first_round_at_0.9": None,
        "min_after": None,
        "collapsed": None,
    }
    assert collapse([0.5, 0.92, 0.3])["collapsed"] is True
    assert collapse([0.5, 0.92, 0.85, 1.0])["collapsed"] is False


def test_a_cut_episode_is_bootstrapped_from_its_last_reward():
    import torch

    rewards = torch.full((1, 3), -1.0)
    value = discounted_value(rewards, torch.tensor([False]), 0.5)
    assert abs(value - (-2.0)) < 1e-6  # -1 - 0.5 - 0.25, then -0.125 / (1 - 0.5)


# -- the preset's discount against the task (the collapse's cause, docs/wallgap.md) --------
import pytest  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from easrl.config import register_configs  # noqa: E402
from paper.probes.wallgap import late_expert, wall_hug, wallgap_rewards  # noqa: E402

CONF = str(Path(__file__).resolve().parents[2] / "conf")


def _preset_gamma(experiment: str) -> float:
    register_configs()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={experiment}"])
    return float(cfg.algo.gamma)


@pytest.fixture(scope="module")
def behaviours():
    """A slow goal path (stand still 100 steps, then the expert) and the wall, 8 worlds."""
    slow, wall = wallgap_rewards(late_expert(100), 8), wallgap_rewards(wall_hug, 8)
    assert bool(slow[1].all()) and not bool(wall[1].any())
    assert float(slow[0].sum(1).mean()) > float(wall[0].sum(1).mean()) + 150
    return slow, wall


def test_at_gamma_099_the_wall_is_worth_more_than_a_slow_goal_path(behaviours):
    slow, wall = behaviours
    assert discounted_value(*wall, 0.99) > discounted_value(*slow, 0.99)


@pytest.mark.parametrize("experiment", ["paper_search", "paper_search_sac"])
def test_under_the_presets_discount_a_slow_goal_path_beats_the_wall(behaviours, experiment):
    """Fails at the paper's 0.99 (the old preset), passes at the task's horizon."""
    slow, wall = behaviours
    gamma = _preset_gamma(experiment)
    assert discounted_value(*slow, gamma) > discounted_value(*wall, gamma) + 100, gamma
