"""Comparison decoders (vae, fixed_vae, segment_library) and build_decoder_from_demos."""

from __future__ import annotations

import pytest
import torch

from easrl.decoders.base import load_decoder, save_decoder
from easrl.decoders.baselines import (
    FixedVAEDecoder,
    SegmentLibraryDecoder,
    VAEDecoder,
    build_fixed_window_dataset,
    build_segment_library,
)
from easrl.decoders.build import DECODER_KINDS, build_decoder_from_demos
from easrl.demos.macro import build_macro_dataset
from easrl.errors import DatasetError, SpecMismatchError

SEG = {"epochs": 30, "max_updates": 300}
MODEL = {"epochs": 3, "channels": 8, "hidden": 16}


def demos(n: int = 8, action_dim: int = 2, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    eps, phases = [], []
    for _ in range(n):
        lens = torch.randint(8, 16, (3,), generator=g).tolist()
        levels = torch.tensor([[0.8] * action_dim, [-0.8] * action_dim, [0.0] * action_dim])
        eps.append(torch.cat([levels[k].expand(m, action_dim) for k, m in enumerate(lens)]))
        phases.append(torch.cat([torch.full((m,), k) for k, m in enumerate(lens)]))
    return eps, phases


@pytest.mark.parametrize("kind", DECODER_KINDS)
def test_every_kind_builds_decodes_and_round_trips(kind, tmp_path):
    eps, phases = demos(action_dim=3)
    dec, report = build_decoder_from_demos(
        eps,
        kind,
        segmentation=SEG,
        model=MODEL,
        true_phases=phases,
        progress=False,
        action_low=-0.9,
        action_high=0.9,
    )
    assert dec.kind == kind and dec.action_dim == 3
    if kind != "fixed_vae":
        assert report["segmentation"]["scores"]["f1"] > 0.8
    for z in (
        torch.randn(16, dec.latent_dim),
        torch.full((2, dec.latent_dim), 1e3),
        torch.full((2, dec.latent_dim), -1e3),
    ):
        actions, length = dec.decode(z)
        assert actions.shape == (z.shape[0], dec.max_length, 3)
        assert ((actions >= -0.9) & (actions <= 0.9)).all()
        assert ((length >= 1) & (length <= dec.max_length)).all()
    path = tmp_path / f"{kind}.pt"
    save_decoder(dec, path)
    back = load_decoder(path, expected_action_dim=3)
    assert type(back) is type(dec)
    z = torch.randn(5, dec.latent_dim)
    assert all(torch.equal(a, b) for a, b in zip(dec.decode(z), back.decode(z)))
    with pytest.raises(SpecMismatchError):
        load_decoder(path, expected_action_dim=2)
    assert report["train"]["length_acc"] >= 0.0 and "mse" in report["train"]


def test_vae_is_one_ladder_and_fixed_vae_fixed_length():
    eps, _ = demos()
    vae, rep = build_decoder_from_demos(eps, "vae", segmentation=SEG, model=MODEL, progress=False)
    assert isinstance(vae, VAEDecoder) and vae.units == [7] and rep["config"]["beta"] == 1.0
    assert rep["capacity"] is None
    fixed, _ = build_decoder_from_demos(eps, "fixed_vae", window=6, model=MODEL, progress=False)
    assert isinstance(fixed, FixedVAEDecoder) and fixed.max_length == 6
    assert fixed.decode(torch.randn(4, fixed.latent_dim))[1].tolist() == [6, 6, 6, 6]


def test_fixed_windows():
    ds = build_fixed_window_dataset([torch.zeros(25, 2), torch.ones(12, 2)], window=10, stride=5)
    assert len(ds) == 4 + 1 and ds.lengths.tolist() == [10] * 5
    assert ds.episode.tolist() == [0, 0, 0, 0, 1]
    with pytest.raises(DatasetError, match="fewer than"):
        build_fixed_window_dataset([torch.zeros(5, 2)], window=10)


def test_segment_library_argmax_and_cap():
    eps = [torch.cat([torch.full((4, 2), 0.5), torch.full((6, 2), -0.5)]) for _ in range(3)]
    ds = build_macro_dataset(eps, [[4]] * 3)
    lib = build_segment_library(ds, max_segments=None)
    assert isinstance(lib, SegmentLibraryDecoder) and lib.latent_dim == 6
    z = torch.zeros(2, 6)
    z[0, 1] = 1.0
    z[1, 0] = 1.0
    actions, length = lib.decode(z)
    assert length.tolist() == [6, 4]
    assert torch.allclose(actions[0, :6], torch.full((6, 2), -0.5))
    small = build_segment_library(ds, max_segments=2)
    assert small.latent_dim == 2 and sorted(small.lengths.tolist()) == [4, 6]  # diverse pick
    with pytest.raises(DatasetError):
        SegmentLibraryDecoder(torch.zeros(2, 3, 2), [0, 3])


def test_pipeline_errors():
    with pytest.raises(ValueError, match="unknown decoder kind"):
        build_decoder_from_demos(demos()[0], "favea", progress=False)
    with pytest.raises(DatasetError, match="no episodes"):
        build_decoder_from_demos([], "favae", progress=False)
    with pytest.raises(DatasetError, match="NaN"):
        build_decoder_from_demos([torch.full((30, 2), float("nan"))], "favae", progress=False)
    with pytest.raises(DatasetError, match="action size"):
        build_decoder_from_demos([torch.zeros(30, 2), torch.zeros(30, 4)], "vae", progress=False)


def _run_script(name: str, *overrides: str, cwd) -> str:
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root), "WANDB_MODE": "disabled"}
    out = subprocess.run(
        [sys.executable, str(root / "scripts" / name), *overrides],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-4000:]
    return out.stdout


@pytest.mark.slow  # two Hydra subprocesses (torch import each): ~30-50 s on a busy CPU
def test_scripts_on_a_user_npz(tmp_path):
    """segment.py and fit_decoder.py on a user's .npz of (T, 3) episodes (no phases)."""
    import json

    import numpy as np

    from easrl.demos.macro import MacroActionDataset

    eps, _ = demos(n=6, action_dim=3)
    npz = tmp_path / "demos.npz"
    np.savez(npz, *[e.numpy() for e in eps])
    seg_dir = tmp_path / "seg"
    stdout = _run_script(
        "segment.py",
        f"demos={npz}",
        f"out_dir={seg_dir}",
        "decoder.segmentation.epochs=20",
        "n_plots=1",
        "progress=false",
        f"hydra.run.dir={tmp_path / 'h1'}",
        cwd=tmp_path,
    )
    assert "cuts per episode" in stdout
    cuts = json.loads((seg_dir / "cut_points.json").read_text())["cut_points"]
    assert len(cuts) == 6 and all(len(c) == 2 for c in cuts)
    assert MacroActionDataset.load(seg_dir / "macro_actions.pt").action_dim == 3
    assert (seg_dir / "segmentation_0.png").stat().st_size < 200_000
    ckpt = tmp_path / "dec.pt"
    _run_script(
        "fit_decoder.py",
        f"demos={npz}",
        f"out={ckpt}",
        "decoder.segmentation.epochs=20",
        "decoder.model.epochs=2",
        "decoder.model.channels=8",
        f"log_dir={tmp_path / 'logs'}",
        f"traversal_plot={tmp_path / 'trav.png'}",
        "progress=false",
        f"hydra.run.dir={tmp_path / 'h2'}",
        cwd=tmp_path,
    )
    dec = load_decoder(ckpt, expected_action_dim=3)
    assert dec.kind == "favae" and dec.checkpoint_meta["demos"] == str(npz)
    assert "kl_0" in dec.checkpoint_meta["final"]
    assert list((tmp_path / "logs").rglob("*.csv"))
    assert (tmp_path / "trav.png").exists()
