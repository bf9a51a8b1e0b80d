"""Segmentation (Algorithm 1): finds switch points; scores; plots; bad input errors."""

from __future__ import annotations

import pytest
import torch

from easrl.demos.segmentation import (
    SegmentationConfig,
    cut_point_scores,
    pick_peaks,
    segment_episodes,
    switch_points,
)
from easrl.errors import DatasetError

FAST = SegmentationConfig(epochs=40, max_updates=400)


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
