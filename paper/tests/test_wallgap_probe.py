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
