"""Segmentation (Algorithm 1): finds switch points; scores; plots; bad input errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from easrl.demos.segmentation import (
    SegmentationConfig,
    cut_point_scores,
    drop_settling_cuts,
    pick_onsets,
    pick_peaks,
    segment_episodes,
    switch_points,
)
from easrl.errors import DatasetError

ROOT = Path(__file__).resolve().parents[2]
# the paper's window 4 with the height rule (the default is windows 2 + 1 with the onset rule)
PAPER = {
    "window": 4,
    "extra_windows": [],
    "peak_rule": "height",
    "min_peak_height": 0.1,
    "settle_radius": 0,
    "smooth_width": 1,
    "command_span": 0,
}
FAST = SegmentationConfig(max_updates=400, **PAPER)  # the plateau stop, at most 400 steps
ONSET: dict = {}  # the defaults


def piecewise(n_eps: int = 6, action_dim: int = 3, seed: int = 0):
    """Piecewise-constant episodes with random phase lengths; returns (episodes, switches)."""
    g = torch.Generator().manual_seed(seed)
    eps, truth = [], []
    for _ in range(n_eps):
        lens = torch.randint(12, 30, (4,), generator=g).tolist()
        levels = [torch.rand(action_dim, generator=g) * 2 - 1]
        while len(levels) < 4:  # each phase differs clearly (>= 0.8 in some channel)
            cand = torch.rand(action_dim, generator=g) * 2 - 1
            if (cand - levels[-1]).abs().max() >= 0.8:
                levels.append(cand)
        ep = torch.cat([levels[k].expand(n, action_dim) for k, n in enumerate(lens)])
        eps.append(ep + 0.01 * torch.randn(ep.shape, generator=g))
        truth.append(torch.cumsum(torch.tensor(lens), 0)[:-1].tolist())
    return eps, truth


def test_finds_switch_points_of_piecewise_constant_sequences():
    eps, truth = piecewise()
    res = segment_episodes(eps, FAST, progress=False)
    scores = cut_point_scores(res.cut_points, truth, tolerance=3)
    assert scores["precision"] >= 0.9 and scores["recall"] >= 0.9, scores
    assert cut_point_scores(res.cut_points, truth, tolerance=1)["f1"] >= 0.9  # refined cuts
    assert len(res.distances) == len(eps)
    assert all(d.shape == (e.shape[0],) for d, e in zip(res.distances, eps))
    assert res.losses[-1] < res.losses[0]


def test_any_action_size_and_deterministic():
    eps, truth = piecewise(n_eps=3, action_dim=7, seed=1)
    a = segment_episodes(eps, FAST, progress=False)
    b = segment_episodes(eps, FAST, progress=False)
    assert a.cut_points == b.cut_points
    assert cut_point_scores(a.cut_points, truth)["f1"] >= 0.8


def test_constant_episode_gets_no_spurious_cuts():
    eps, _ = piecewise(n_eps=4, action_dim=2)
    eps.append(torch.full((50, 2), 0.3))
    res = segment_episodes(eps, FAST, progress=False)
    assert res.cut_points[-1] == []


def test_min_distance_and_height_rules():
    d = torch.tensor([0.0, 1.0, 0.9, 1.2, 0.0, 0.1, 0.0, 3.0, 0.0])
    assert pick_peaks(d, 0.5, 1) == [1, 3, 7]
    assert pick_peaks(d, 0.5, 3) == [3, 7]
    assert pick_peaks(d, 2.0, 1) == [7]


def test_scores_and_switch_points():
    assert switch_points(torch.tensor([0, 0, 1, 1, 2, 2, 2])) == [2, 4]
    s = cut_point_scores([[10, 20], [5]], [[12, 40], []], tolerance=3)
    assert s["true_positives"] == 1 and s["precision"] == pytest.approx(1 / 3)
    assert s["recall"] == pytest.approx(0.5)
    # one prediction cannot match two true points
    assert cut_point_scores([[10]], [[9, 11]])["true_positives"] == 1


def test_plot_segmentation(tmp_path):
    eps, truth = piecewise(n_eps=2)
    res = segment_episodes(eps, SegmentationConfig(epochs=2), progress=False)
    from easrl.plots import plot_segmentation

    path = tmp_path / "seg.png"
    plot_segmentation(eps[0], res.distances[0], res.cut_points[0], truth[0], path=path)
    assert 0 < path.stat().st_size < 200_000


@pytest.mark.parametrize(
    "episodes, match",
    [
        ([], "no episodes"),
        ([torch.zeros(3, 2)], "fewer than"),
        ([torch.zeros(20, 2), torch.zeros(20, 3)], "action size"),
        ([torch.zeros(20)], "2-D"),
        ([torch.full((20, 2), float("nan"))], "NaN"),
    ],
)
def test_bad_input(episodes, match):
    with pytest.raises(DatasetError, match=match):
        segment_episodes(episodes, FAST, progress=False)


def test_bad_config():
    with pytest.raises(ValueError, match="window"):
        SegmentationConfig(window=0)
    with pytest.raises(ValueError, match="unknown segmentation settings"):
        SegmentationConfig.from_dict({"windw": 4})
    with pytest.raises(ValueError, match="peak_rule must be one of height, onset"):
        SegmentationConfig(peak_rule="prominence")
    with pytest.raises(ValueError, match="onset_rise"):
        SegmentationConfig(onset_rise=0.0)
    with pytest.raises(ValueError, match="extra_windows"):
        SegmentationConfig(window=4, extra_windows=[4])  # the main window again
    with pytest.raises(ValueError, match="extra_windows"):
        SegmentationConfig(extra_windows=[0])
    with pytest.raises(ValueError, match="settle_radius"):
        SegmentationConfig(settle_radius=-1)
    with pytest.raises(ValueError, match="onset_window"):
        SegmentationConfig(onset_window=0)


def test_defaults_are_the_onset_rule_and_the_yaml_matches():
    from omegaconf import OmegaConf

    cfg = SegmentationConfig()
    assert (cfg.window, cfg.n_features, cfg.peak_rule, cfg.extra_windows) == (2, 4, "onset", [1])
    assert cfg.min_distance == 2 and cfg.settle_radius == 5 and cfg.settle_skip_binary
    assert cfg.onset_since_peak and cfg.onset_rise == 0.6
    assert SegmentationConfig(window=4, peak_rule="height").min_distance == 5
    assert SegmentationConfig(peak_rule="onset").min_distance == 2
    block = OmegaConf.to_container(OmegaConf.load(ROOT / "conf/decoder/favae.yaml"))["segmentation"]
    assert SegmentationConfig.from_dict(block) == cfg


def test_onset_rule_keeps_jumps_and_drops_slow_bends():
    d = torch.tensor([0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.5, 1.0, 1.5, 2.0, 1.5, 1.0, 0.0])
    assert pick_peaks(d, 0.5, 2) == [3, 9]
    assert pick_onsets(d, 0.5, 2, rise=0.8, window=3) == [3]
    assert pick_onsets(d, 0.5, 2, rise=0.2, window=3) == [3, 9]
    # a rise measured against the padding (before `first`) does not count
    assert pick_onsets(d, 0.5, 2, rise=0.8, window=3, first=3) == []


def test_onset_since_peak_measures_the_rise_from_the_dip_after_the_previous_peak():
    # a bump on a distance that stays high after a switch: without since_peak it counts by
    # the quiet before that switch; with it, by the dip since (1.6): too small a rise
    bump = torch.tensor([0.0, 0.0, 0.0, 2.0, 1.6, 2.2, 0.3, 0.0, 0.0])
    assert pick_onsets(bump, 0.5, 2, rise=0.6, window=6) == [3, 5]
    assert pick_onsets(bump, 0.5, 2, rise=0.6, window=6, since_peak=True) == [3]
    # a second switch 2 steps after the first, with a deep dip between them: kept
    second = torch.tensor([0.0, 0.0, 0.0, 2.0, 0.3, 2.5, 0.3, 0.0])
    assert pick_onsets(second, 0.5, 2, rise=0.6, window=6, since_peak=True) == [3, 5]


def _hand_demos(n: int = 12):
    from easrl.demos.dataset import collect_demos
    from easrl.envs import make_env, make_expert

    env = make_env("RobotHand", num_envs=n, seed=0)
    demos = collect_demos(env, make_expert("RobotHand", env), n, seed=0, progress=False)
    return demos.action_episodes(), [switch_points(p) for p in demos.phase_episodes()]


def test_onset_rule_cuts_smooth_ramps_once_per_switch():
    """Proportional-control demos: the height rule over-cuts the ramps, the onset rule not."""
    eps, truth = _hand_demos()
    # the old fixed schedule (the plateau-stopped default leaves the height rule at precision
    # 0.91 on these 12 demos: fewer, but still extra cuts along the ramps)
    short = {"epochs": 100, "max_updates": 400, "lr": 1e-3, "batch_size": 32, "plateau_tol": 0.0}
    height = segment_episodes(eps, SegmentationConfig(**short, **PAPER), progress=False)
    onset = segment_episodes(eps, SegmentationConfig(**short, **ONSET), progress=False)
    old, new = cut_point_scores(height.cut_points, truth), cut_point_scores(onset.cut_points, truth)
    assert old["precision"] < 0.8 and old["mean_pred_per_episode"] > 7  # cuts along ramps
    assert new["f1"] >= 0.95 and new["precision"] >= 0.95, new
    assert all(0 < c < len(e) for cuts, e in zip(onset.cut_points, eps) for c in cuts)
    assert all(min(cuts) > 10 for cuts in onset.cut_points)  # no cut for the first ramp
    assert sorted(onset.scale_distances) == [1, 2]
    assert onset.distances[0].shape == (eps[0].shape[0],)
    assert torch.equal(onset.distances[0], onset.scale_distances[2][0])


def test_extra_windows_resolve_two_step_phases():
    """Phases shorter than the paper's window: window 4 merges them, windows 2 + 1 do not."""
    g = torch.Generator().manual_seed(0)
    levels = torch.tensor([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 1.0]])
    eps, truth = [], []
    for _ in range(8):
        a, b, c = torch.randint(8, 15, (3,), generator=g).tolist()
        lens = [a, 2, b, 2, c]
        eps.append(torch.cat([lv.expand(n, 2) for lv, n in zip(levels, lens)]))
        truth.append(torch.cumsum(torch.tensor(lens), 0)[:-1].tolist())
    short = {"epochs": 100, "max_updates": 400}
    paper = segment_episodes(eps, SegmentationConfig(**short, **PAPER), progress=False)
    ours = segment_episodes(eps, SegmentationConfig(**short, **ONSET), progress=False)
    assert cut_point_scores(paper.cut_points, truth, tolerance=0)["recall"] <= 0.6
    assert ours.cut_points == truth  # exact, 2 steps apart


def test_height_rule_with_extra_windows_merges_scales():
    eps, truth = piecewise(n_eps=4)
    cfg = SegmentationConfig(max_updates=400, **{**PAPER, "extra_windows": [2]}, merge_distance=3)
    res = segment_episodes(eps, cfg, progress=False)
    assert sorted(res.scale_distances) == [2, 4]
    assert cut_point_scores(res.cut_points, truth, tolerance=3)["f1"] >= 0.9
    assert all(b - a > 3 for cuts in res.cut_points for a, b in zip(cuts, cuts[1:]))


def test_drop_settling_cuts():
    a = torch.zeros(20, 3)
    a[2:, 0] = 1.0  # x starts (2)
    a[4:, 1] = 1.0  # y starts (4)
    a[6:, 0] = 0.0  # x comes to rest while y moves (6): settles, near 4: dropped
    a[12:, 1] = 0.0  # y comes to rest, all still (12): a stop, kept
    a[15:, 2] = -1.0  # z starts (15)
    assert drop_settling_cuts([[2, 4, 6, 12, 15]], [a], radius=2) == [[2, 4, 12, 15]]
    assert drop_settling_cuts([[2, 4, 6, 12, 15]], [a], radius=1) == [[2, 4, 6, 12, 15]]
    b = a.clone()
    b[6:, 0] = -1.0  # x reverses instead: a start, kept
    assert drop_settling_cuts([[2, 4, 6]], [b], radius=2) == [[2, 4, 6]]
    with pytest.raises(ValueError, match="episodes"):
        drop_settling_cuts([[1], [2]], [a], radius=2)
    eps, truth = piecewise(n_eps=3)
    plain = {"max_updates": 400, "command_span": 0, "settle_skip_binary": False}
    res = segment_episodes(eps, SegmentationConfig(**plain, settle_radius=3), progress=False)
    unfiltered = segment_episodes(eps, SegmentationConfig(**plain, settle_radius=0), False)
    assert res.cut_points == drop_settling_cuts(unfiltered.cut_points, eps, 3)


def test_settle_filter_can_leave_a_held_gripper_out_of_motion():
    """A held gripper command (always -1) is not motion: with ``skip_binary`` the final stop
    of x and y is a stop (kept), not a settle next to y's start (dropped without it)."""
    a = torch.zeros(16, 3)
    a[:, 2] = -1.0  # gripper closed throughout
    a[2:, 0] = 1.0  # x starts (2)
    a[5:, 1] = 1.0  # y starts (5)
    a[9:, :2] = 0.0  # x and y stop (9)
    cuts = [[2, 5, 9]]
    assert drop_settling_cuts(cuts, [a], radius=5) == [[2, 5]]
    assert drop_settling_cuts(cuts, [a], radius=5, skip_binary=True) == [[2, 5, 9]]
    b = a.clone()
    b[7:, 0] = 0.0  # x alone comes to rest while y moves (7): a settle either way
    assert drop_settling_cuts([[2, 5, 7, 9]], [b], radius=5, skip_binary=True) == [[2, 5, 9]]


def test_benchmark_script_smoke(tmp_path, capsys):
    import json

    from omegaconf import OmegaConf

    from benchmarks import segmentation as bench

    out = tmp_path / "scores.json"
    options = OmegaConf.load(ROOT / "conf" / "benchmark.yaml").segmentation
    options.update(demos=6, sets=["ContinuousWorld-DownOnly"], json=str(out), figures=str(tmp_path))
    results = bench.main(options, quick=True)
    printed = capsys.readouterr().out
    assert "ContinuousWorld-DownOnly" in printed and "onset+settle" in printed
    scores = json.loads(out.read_text())["results"][0]["scores"]
    assert scores["paper"]["f1"] >= 0.99 and scores["onset"]["f1"] >= 0.99
    assert (tmp_path / "segmentation_ContinuousWorld-DownOnly.png").stat().st_size > 10_000
    assert results[0]["n_demos"] == 6


def test_drop_decay_cuts_keeps_switches_and_drops_kinks_of_a_lumpy_decay():
    from easrl.demos.cut_points import drop_decay_cuts

    # x saturates, decays by uneven steps (kinks at 5 and 7), then a new command at 10;
    # y starts at 10 too; a bang-bang stop of y at 13 is a switch, not a decay
    x = torch.tensor([0.0, 1.0, 1.0, 1.0, 0.8, 0.5, 0.45, 0.2, 0.15, 0.1, -1.0, -1.0, -1.0])
    y = torch.tensor([0.0] * 10 + [1.0, 1.0, 1.0])
    a = torch.stack([x, y], -1)
    stop = torch.cat([a, torch.tensor([[-1.0, 0.0], [-1.0, 0.0]])])
    assert drop_decay_cuts([[1, 5, 7, 10, 13]], [stop], span=1) == [[1, 10, 13]]
    with pytest.raises(ValueError, match="span must be >= 1"):
        drop_decay_cuts([[1]], [a], span=0)
    with pytest.raises(ValueError, match="cut_points has 2 episodes"):
        drop_decay_cuts([[1], [2]], [a])
