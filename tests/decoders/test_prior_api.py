"""``fit_prior_for_decoder``: a skill prior for a decoder file from demos (issue 46, item 9)."""

from __future__ import annotations

import pytest
import torch

from easrl.decoders.base import load_decoder, save_decoder
from easrl.decoders.favae import FAVAEDecoder
from easrl.decoders.skill_prior import PriorFitConfig, fit_prior_for_decoder
from easrl.errors import DatasetError

CFG = PriorFitConfig(max_steps=30, hidden=[16])


def _demos(n: int = 8):
    g = torch.Generator().manual_seed(0)
    actions = [torch.rand(12, 2, generator=g) * 2 - 1 for _ in range(n)]
    observations = [torch.randn(12, 5, generator=g) for _ in range(n)]
    return actions, observations, [[4, 8]] * n


def test_the_decoder_files_cut_points_fit_the_same_prior(tmp_path):
    actions, observations, cuts = _demos()
    torch.manual_seed(0)
    save_decoder(
        FAVAEDecoder(action_dim=2, max_length=4, units=[2, 1]),
        tmp_path / "d.pt",
        meta={"cut_points": cuts},
    )
    dec = load_decoder(tmp_path / "d.pt")
    stored, report = fit_prior_for_decoder(dec, actions, observations, cfg=CFG)
    given, _ = fit_prior_for_decoder(dec, actions, observations, cut_points=cuts, cfg=CFG)
    obs = torch.randn(4, 5)
    loc, scale = stored(obs)  # p(z | s)
    assert loc.shape == (4, dec.latent_dim) and bool((scale > 0).all())
    assert all(torch.equal(a, b) for a, b in zip(stored(obs), given(obs)))
    assert report["n_demos"] == 8 and report["train"]["n_segments"] > 0


def test_no_cut_points_is_a_one_line_error():
    actions, observations, _ = _demos(2)
    dec = FAVAEDecoder(action_dim=2, max_length=4, units=[2, 1])
    with pytest.raises(DatasetError, match="no cut points for the prior.*pass cut_points="):
        fit_prior_for_decoder(dec, actions, observations, cfg=CFG)
    with pytest.raises(DatasetError, match="1 episodes of cut points for 2 demos"):
        fit_prior_for_decoder(dec, actions, observations, cut_points=[[4]], cfg=CFG)
