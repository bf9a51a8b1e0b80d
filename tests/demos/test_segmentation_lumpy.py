"""Issue 47: lumpy proportional-control demos (the generator's labels, the new cut rule), the
plateau-stopped autoencoder training and the one-thread guarantee of segment_episodes."""

from __future__ import annotations

import math

import pytest
import torch

import easrl.demos.segmentation as segmentation
from easrl.demos.cut_points import drop_decay_cuts
from easrl.demos.segmentation import (
    SegmentationConfig,
    WindowAutoencoder,
    cut_point_scores,
    segment_episodes,
    smooth_jittery_channels,
    switch_points,
)
from easrl.demos.window_autoencoder import AdamTrainer
from easrl.envs.hand_experts import LUMPY_CONTROL, RobotHandExpert
from easrl.envs.robot_hand import RobotHandEnv
from easrl.errors import DatasetError


def expert_phases(n: int = 8, **kwargs) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Actions ``[n, T, 4]``, phases ``[n, T]`` and done flags ``[n, T]`` of a rollout."""
    env = RobotHandEnv(batch_size=[n])
    env.set_seed(0)
    expert = RobotHandExpert(env.physics, seed=0, **kwargs)
    td = env.rollout(600, expert, break_when_all_done=True, break_when_any_done=False)
    done = td["next", "terminated"] | td["next", "truncated"]
    return td["action"], td["expert_phase"], done.squeeze(-1)


@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_lumpy_generator_labels_every_phase_once_in_order(noise):
    actions, phases, done = expert_phases(**LUMPY_CONTROL, noise=noise)
    for a, p, d in zip(actions, phases, done):
        end = int(d.nonzero()[0]) + 1  # the first episode of each world
        labels = p[:end]
        switches = switch_points(labels)
        assert len(switches) == 6, switches  # no chatter: 6 switches, each phase once
        assert torch.unique_consecutive(labels).tolist() == list(range(7))
        # lumpy commands: the grasp channel holds +-0.5, the velocity commands saturate
        grasp = a[:end, 3]
        assert set(grasp.unique().tolist()) == {-0.5, 0.5}
        assert float(a[:end, :2].abs().max()) > 0.95


def lumpy_episode(seed: int) -> tuple[torch.Tensor, list[int]]:
    """Two velocity channels and a binary one: each velocity channel in turn jumps to
    saturation, holds it, then decays to 0 by uneven steps (a gain jittering +-50%); idle
    channels jitter by 0.01; the binary channel flips once. Returns (actions, switches)."""
    g = torch.Generator().manual_seed(seed)
    parts, switches, t = [], [], 10

    def decay(length: int, sign: float) -> torch.Tensor:
        error = 3.0 * 0.85 ** torch.arange(float(length))
        gain = 1.0 + 0.5 * (2 * torch.rand(length, generator=g) - 1)
        return sign * (gain * error).clamp(max=1.0)

    for channel, sign in ((0, 1.0), (1, -1.0), (0, -1.0)):
        length = 45
        phase = 0.01 * torch.randn(length, 3, generator=g)
        phase[:, channel] = decay(length, sign)
        parts.append(phase)
        t += length
        switches.append(t)
    ep = torch.cat([0.01 * torch.randn(10, 3, generator=g), *parts])
    ep[:55, 2], ep[55:, 2] = -0.5, 0.5  # the binary channel flips with the second switch
    return ep, [10, *switches[:-1]]


def test_new_rule_cuts_a_lumpy_decay_only_at_its_switches():
    eps, truth = zip(*(lumpy_episode(s) for s in range(6)))
    new = segment_episodes(list(eps), SegmentationConfig(), progress=False)
    scores = cut_point_scores(new.cut_points, list(truth), tolerance=2)
    assert scores["precision"] == 1.0 and scores["recall"] == 1.0, new.cut_points
    old = SegmentationConfig(smooth_width=1, command_span=0)  # the kinks of the decay cut
    old_cuts = segment_episodes(list(eps), old, progress=False).cut_points
    assert sum(map(len, old_cuts)) > sum(map(len, new.cut_points))


def test_command_filter_keeps_jumps_drops_decay_kinks():
    x = torch.tensor([0.0, 0.0, 1.0, 1.0, 0.6, 0.5, 0.2, 0.18, 0.1, -1.0, -1.0, -0.5])
    a = torch.stack([x, torch.zeros_like(x)], -1)
    assert drop_decay_cuts([[2, 4, 6, 9]], [a], span=1) == [[2, 9]]


def test_median_only_on_jittery_channels():
    g = torch.Generator().manual_seed(0)
    lumpy = (0.9 ** torch.arange(40.0)) * (1 + 0.5 * (2 * torch.rand(40, generator=g) - 1))
    step = torch.cat([torch.zeros(20), torch.ones(20)])  # bang-bang: left alone
    ramp = torch.linspace(0, 1, 40)  # smooth: left alone
    ep = torch.stack([lumpy, step, ramp], -1)
    out = smooth_jittery_channels([ep], width=5)[0]
    assert torch.equal(out[:, 1:], ep[:, 1:])
    second = (out[2:, 0] - 2 * out[1:-1, 0] + out[:-2, 0]).abs().sum()
    assert second < (ep[2:, 0] - 2 * ep[1:-1, 0] + ep[:-2, 0]).abs().sum()
    assert smooth_jittery_channels([ep], width=1)[0] is ep
    with pytest.raises(ValueError, match="odd"):
        smooth_jittery_channels([ep], width=4)
    with pytest.raises(ValueError, match="smooth_width"):
        SegmentationConfig(smooth_width=2)


def test_segmentation_runs_on_one_thread_and_restores_the_callers(monkeypatch):
    seen = []
    fit = segmentation._fit_scale

    def spy(*args, **kwargs):
        seen.append(torch.get_num_threads())
        return fit(*args, **kwargs)

    monkeypatch.setattr(segmentation, "_fit_scale", spy)
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        a = torch.zeros(40, 2)
        a[20:, 0] = 1.0
        segment_episodes([a], SegmentationConfig(epochs=5), progress=False)
        assert seen and set(seen) == {1}
        assert torch.get_num_threads() == 2
        with pytest.raises(DatasetError):  # restored when it raises too
            segment_episodes([torch.zeros(0, 2)], progress=False)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)


def piecewise(n_eps: int = 4) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    eps = []
    for _ in range(n_eps):
        levels = torch.rand(4, 2, generator=g) * 2 - 1
        eps.append(levels.repeat_interleave(15, 0) + 0.01 * torch.randn(60, 2, generator=g))
    return eps


def test_training_stops_on_a_plateau():
    eps = piecewise()
    cfg = SegmentationConfig(extra_windows=[], plateau_tol=0.01, max_updates=20_000, epochs=5000)
    res = segment_episodes(eps, cfg, progress=False)
    rounds = len(res.losses)
    n = sum(e.shape[0] + cfg.window + 1 for e in eps)  # windows of the edge-padded episodes
    assert res.batch_size == min(cfg.batch_size, n)
    assert 2 < rounds < 20_000 // cfg.plateau_updates  # stopped well before the cap
    # the last plateau_patience rounds improved on the best before them by < plateau_tol
    best = min(res.losses[: -cfg.plateau_patience])
    for loss in res.losses[-cfg.plateau_patience :]:
        assert loss >= best * (1 - cfg.plateau_tol) - 1e-5
    # a looser tolerance stops sooner, a tighter one later
    loose = segment_episodes(eps, SegmentationConfig(**{**vars(cfg), "plateau_tol": 0.1}), False)
    assert len(loose.losses) <= rounds
    # plateau_tol = 0: the fixed schedule, one loss per epoch
    fixed = SegmentationConfig(extra_windows=[], plateau_tol=0.0, epochs=7)
    assert len(segment_episodes(eps, fixed, progress=False).losses) == 7


def test_training_respects_the_update_cap():
    cfg = SegmentationConfig(
        extra_windows=[], plateau_tol=1e-9, max_updates=250, batch_size=16, plateau_patience=100
    )
    res = segment_episodes(piecewise(), cfg, progress=False)
    assert len(res.losses) == math.ceil(250 / cfg.plateau_updates)


def test_hand_written_adam_matches_torch():
    torch.manual_seed(0)
    a, b = WindowAutoencoder(6, 3, 16), WindowAutoencoder(6, 3, 16)
    b.load_state_dict(a.state_dict())
    opt = torch.optim.Adam(a.parameters(), lr=1e-2)
    trainer = AdamTrainer(b, 1e-2)
    for _ in range(20):
        x = torch.randn(32, 6)
        loss = (a(x) - x).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        assert trainer.step(x) == pytest.approx(float(loss.detach()), rel=1e-4)
    trainer.write_back()
    for p, q in zip(a.parameters(), b.parameters()):
        assert torch.allclose(p, q, atol=1e-5)
