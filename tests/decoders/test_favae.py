"""FAVAE: loss decreases and reconstructs a toy set; decode contract; checkpoints; errors."""

from __future__ import annotations

import pytest
import torch

from easrl.decoders.base import load_decoder, save_decoder
from easrl.decoders.favae import (
    FAVAE,
    FAVAEConfig,
    FAVAEDecoder,
    evaluate_decoder,
    favae_loss,
    train_favae,
)
from easrl.demos.macro import build_macro_dataset
from easrl.errors import CheckpointError, DatasetError, LatentActionError, SpecMismatchError


def toy_dataset(n: int = 24, seed: int = 0):
    """Two kinds of macro actions of different levels and lengths (4 and 7 steps)."""
    g = torch.Generator().manual_seed(seed)
    eps, cuts = [], []
    for _ in range(n):
        a = 0.4 + 0.4 * torch.rand(1, generator=g).item()
        eps.append(
            torch.cat(
                [torch.tensor([[a, -a]]).expand(4, 2), torch.tensor([[-a, 0.2]]).expand(7, 2)]
            )
        )
        cuts.append([4])
    return build_macro_dataset(eps, cuts, action_low=-1.0, action_high=1.0)


@pytest.fixture(scope="module")
def trained():
    ds = toy_dataset()
    cfg = FAVAEConfig(units=[2, 1], channels=16, hidden=32, epochs=150, batch_size=16, beta=0.01)
    return ds, *train_favae(ds, cfg, progress=False)


def test_loss_decreases_and_reconstructs(trained):
    ds, dec, report = trained
    hist = report["history"]
    assert hist[-1]["loss"] < 0.5 * hist[0]["loss"]
    scores = evaluate_decoder(dec, ds)
    assert scores["mse"] < 0.02, scores
    assert scores["length_acc"] == 1.0, scores
    assert set(report["final"]) >= {"recon", "kl_0", "kl_1", "mse"}


def test_decode_contract(trained):
    _, dec, _ = trained
    for z in (
        torch.randn(64, dec.latent_dim) * 3,
        torch.full((2, dec.latent_dim), 1e3),
        torch.full((2, dec.latent_dim), -1e3),
        torch.zeros(1, dec.latent_dim),
    ):
        actions, length = dec.decode(z)
        assert actions.shape == (z.shape[0], dec.max_length, 2) and length.dtype == torch.long
        assert torch.isfinite(actions).all()
        assert ((actions >= -1) & (actions <= 1)).all()
        assert ((length >= 1) & (length <= dec.max_length)).all()
    z = torch.randn(2, 3, dec.latent_dim)
    a1, l1 = dec.decode(z)
    a2, l2 = dec.decode(z)
    assert a1.shape == (2, 3, dec.max_length, 2) and l1.shape == (2, 3)
    assert torch.equal(a1, a2) and torch.equal(l1, l2)  # deterministic (decoder mean)
    batched = dec.decode(z.reshape(6, -1))[0]
    assert torch.allclose(batched.reshape(a1.shape), a1, atol=1e-6)


def test_decode_with_mask_is_hard_forward_and_soft_backward(trained):
    """The executed-step mask equals decode()'s lengths; its gradient reaches z."""
    _, dec, _ = trained
    z = (torch.randn(32, dec.latent_dim) * 2).requires_grad_(True)
    actions, mask = dec.decode_with_mask(z)
    ref_actions, lengths = dec.decode(z.detach())
    torch.testing.assert_close(actions.detach(), ref_actions)
    steps = torch.arange(dec.max_length)
    assert torch.equal(mask.detach(), (steps < lengths.unsqueeze(-1)).float())
    mask.sum().backward()  # d(length)/dz through the on/off logits (straight-through)
    assert z.grad is not None and z.grad.abs().sum() > 0


def test_min_length_floors_the_mask_and_keeps_the_gradient_past_the_floor(trained):
    """With ``min_length`` the first steps always run (no gradient there); the rest is as before."""
    _, dec, _ = trained
    z = (torch.randn(64, dec.latent_dim) * 2).requires_grad_(True)
    _, raw_lengths = dec.decode(z.detach())
    floor = int(raw_lengths.min()) + 2
    dec.min_length = floor
    try:
        actions, mask = dec.decode_with_mask(z)
        steps = torch.arange(dec.max_length)
        floored = raw_lengths.clamp(min=floor)
        assert torch.equal(mask.detach(), (steps < floored.unsqueeze(-1)).float())
        assert bool((raw_lengths < floor).any())  # the floor changed some macros
        grads = torch.autograd.grad(mask[:, :floor].sum(), z, allow_unused=True, retain_graph=True)[
            0
        ]
        assert grads is None or grads.abs().sum() == 0  # always-run steps: constant
        mask.sum().backward()
        assert z.grad is not None and z.grad.abs().sum() > 0
    finally:
        dec.min_length = 1


def test_decode_bad_latents(trained):
    _, dec, _ = trained
    with pytest.raises(LatentActionError, match="NaN"):
        dec.decode(torch.full((1, dec.latent_dim), float("nan")))
    with pytest.raises(SpecMismatchError, match="latents of size"):
        dec.decode(torch.zeros(1, dec.latent_dim + 1))


def test_checkpoint_round_trip(trained, tmp_path):
    _, dec, report = trained
    path = tmp_path / "favae.pt"
    save_decoder(dec, path, meta={"final": report["final"], "demos": "toy"})
    back = load_decoder(path, expected_action_dim=2)
    assert isinstance(back, FAVAEDecoder) and back.checkpoint_meta["demos"] == "toy"
    z = torch.randn(8, dec.latent_dim)
    assert all(torch.equal(a, b) for a, b in zip(dec.decode(z), back.decode(z)))
    with pytest.raises(SpecMismatchError, match="size 2"):
        load_decoder(path, expected_action_dim=4)
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(path.read_bytes()[:100])
    with pytest.raises(CheckpointError):
        load_decoder(corrupt)


def test_capacity_auto_and_fixed():
    ds = toy_dataset(8)
    cfg = FAVAEConfig(units=[2, 1], channels=8, hidden=16, epochs=3, capacity="auto")
    _, report = train_favae(ds, cfg, progress=False)
    assert report["probe_kl"] is not None and len(report["capacity"]) == 2
    assert report["capacity"] == report["probe_kl"]
    cfg = FAVAEConfig(units=[2, 1], channels=8, hidden=16, epochs=2, capacity=[3.0, 1.0])
    assert train_favae(ds, cfg, progress=False)[1]["capacity"] == [3.0, 1.0]


def test_capacity_term():
    torch.manual_seed(0)
    m = FAVAE(2, 6, [2, 1], channels=8, hidden=16)
    x = toy_dataset(4).sequences[:, :6]
    torch.manual_seed(1)
    _, s0 = favae_loss(m, x, beta=0.0)
    torch.manual_seed(1)
    loss, s1 = favae_loss(m, x, beta=2.0, capacity=[100.0, 100.0])
    expected = s0["recon"] + 2.0 * ((100 - s1["kl_0"]) + (100 - s1["kl_1"]))
    assert float(loss) == pytest.approx(expected, rel=1e-4)


def test_errors():
    with pytest.raises(ValueError, match="capacity"):
        FAVAEConfig(units=[4, 2, 1], capacity=[1.0, 2.0])
    with pytest.raises(ValueError, match="unknown FAVAE settings"):
        FAVAEConfig.from_dict({"epochz": 3})
    ds = toy_dataset(2)
    with pytest.raises(DatasetError, match="empty"):
        train_favae(
            ds.subset(torch.zeros(len(ds), dtype=torch.bool)), FAVAEConfig(epochs=1), progress=False
        )
    ds.sequences[0, 0, 0] = float("nan")
    with pytest.raises(DatasetError, match="NaN"):
        train_favae(ds, FAVAEConfig(epochs=1), progress=False)


def test_traversal_plot(trained, tmp_path):
    from easrl.plots import plot_traversal

    _, dec, _ = trained
    path = tmp_path / "trav.png"
    plot_traversal(dec, ladder=1, unit=0, path=path)
    assert 0 < path.stat().st_size < 200_000
    with pytest.raises(ValueError, match="out of range"):
        plot_traversal(dec, ladder=1, unit=3)


def test_channels_last_decode_matches_the_sequential_output_stack():
    """decode_steps is a faster layout of self.out: same values and input gradients."""
    torch.manual_seed(0)
    model = FAVAE(action_dim=3, max_length=20, units=[4, 2, 1])
    seq = torch.randn(5, model.channels, 20, requires_grad=True)
    reference = model.out(seq).transpose(1, 2)
    fast = model.decode_steps(seq)
    assert fast.shape == (5, 20, 5)
    torch.testing.assert_close(fast, reference, rtol=1e-5, atol=1e-5)
    (g_ref,) = torch.autograd.grad(reference.square().sum(), seq)
    (g_fast,) = torch.autograd.grad(fast.square().sum(), seq)
    torch.testing.assert_close(g_fast, g_ref, rtol=1e-5, atol=1e-5)


@pytest.fixture(scope="module")
def long_horizon_decoder():
    """A FAVAE over 24-step sequences whose macros run 3 or 6 steps."""
    g = torch.Generator().manual_seed(1)
    eps, cuts = [], []
    for _ in range(24):
        a = 0.3 + 0.5 * torch.rand(1, generator=g).item()
        eps.append(
            torch.cat([torch.tensor([[a, -a]]).expand(3, 2), torch.tensor([[-a, a]]).expand(6, 2)])
        )
        cuts.append([3])
    ds = build_macro_dataset(eps, cuts, max_length=24, action_low=-1.0, action_high=1.0)
    cfg = FAVAEConfig(units=[2, 1], channels=16, hidden=32, epochs=150, batch_size=16, beta=0.01)
    return train_favae(ds, cfg, progress=False)[0]


def test_a_decode_horizon_gives_the_whole_decode_s_features_and_gradients(long_horizon_decoder):
    """``decode_with_mask(z, horizon)`` computes fewer steps where the macro stopped before
    them: masks, executed actions and the gradient to z are those of the whole decode, also
    for latents whose macro runs past the horizon (decoded whole)."""
    from easrl.agents.networks import summarise_macro

    dec = long_horizon_decoder
    z = torch.cat([torch.randn(60, dec.latent_dim), torch.full((4, dec.latent_dim), 40.0)])
    _, lengths = dec.decode(z)
    assert bool((lengths < 8).any())
    for horizon in (6, 10, 24, 100):
        whole_z, cut_z = z.clone().requires_grad_(), z.clone().requires_grad_()
        actions, mask = dec.decode_with_mask(whole_z)
        cut_actions, cut_mask = dec.decode_with_mask(cut_z, horizon=horizon)
        assert cut_actions.shape == actions.shape and torch.equal(cut_mask, mask)
        torch.testing.assert_close(
            cut_actions * cut_mask[..., None], actions * mask[..., None], atol=1e-5, rtol=1e-5
        )
        summarise_macro(actions, mask).sum().backward()
        summarise_macro(cut_actions, cut_mask).sum().backward()
        torch.testing.assert_close(cut_z.grad, whole_z.grad, atol=1e-4, rtol=1e-3)


def test_a_decode_horizon_must_be_positive(long_horizon_decoder):
    with pytest.raises(ValueError, match="horizon"):
        long_horizon_decoder.decode_with_mask(torch.zeros(2, 3), horizon=0)
