"""Macro-action dataset: padding, on/off channels, splitting, normalisation, save/load."""

from __future__ import annotations

import pytest
import torch

from easrl.demos.macro import MacroActionDataset, build_macro_dataset, split_segment
from easrl.errors import CheckpointError, DatasetError


def test_channels_and_normalisation():
    ep = torch.cat([torch.full((3, 2), 0.5), torch.full((5, 2), -0.5)])
    ds = build_macro_dataset([ep], [[3]], action_low=-1.0, action_high=1.0)
    assert ds.max_length == 5 and ds.lengths.tolist() == [3, 5]
    A = ds.action_dim
    assert A == 2 and ds.sequences.shape == (2, 5, 4)
    on, off = ds.sequences[..., A], ds.sequences[..., A + 1]
    assert on[0].tolist() == [1, 1, 1, 0, 0] and off[0].tolist() == [0, 0, 0, 1, 1]
    assert torch.equal(on + off, torch.ones_like(on))
    assert torch.allclose(ds.actions(0), torch.full((3, 2), 0.5))
    assert torch.allclose(ds.actions(1), torch.full((5, 2), -0.5))
    assert torch.all(ds.sequences[0, 3:, :A] == 0)  # padding
    assert torch.allclose(ds.mean, ep.mean(0))


def test_long_segments_are_split_not_dropped():
    ep = torch.randn(23, 3).clamp(-1, 1)
    ds = build_macro_dataset([ep], [[3]], max_length=6)
    assert ds.lengths.sum() == 23 and ds.lengths.max() <= 6
    rebuilt = torch.cat([ds.actions(i) for i in range(len(ds))])
    assert torch.allclose(rebuilt, ep, atol=1e-5)
    assert split_segment(20, 6) == [5, 5, 5, 5]


def test_save_load_split_summary(tmp_path):
    eps = [torch.randn(30, 2).clamp(-1, 1) for _ in range(10)]
    ds = build_macro_dataset(eps, [[10, 20]] * 10, action_low=[-1, -2], action_high=[1, 2])
    path = tmp_path / "macro.pt"
    ds.save(path)
    back = MacroActionDataset.load(path)
    assert torch.equal(back.sequences, ds.sequences) and torch.equal(
        back.action_high, ds.action_high
    )
    train, val = ds.split(0.2, seed=0)
    assert len(train) + len(val) == len(ds) and len(val) == 6
    assert not set(train.episode.tolist()) & set(val.episode.tolist())
    text = ds.summary()
    assert "30 segments" in text and "ch1" in text and "histogram" in text


def test_errors(tmp_path):
    with pytest.raises(DatasetError, match="cut-point lists"):
        build_macro_dataset([torch.zeros(5, 2)], [[1], [2]])
    with pytest.raises(DatasetError, match="outside"):
        build_macro_dataset([torch.zeros(5, 2)], [[5]])
    with pytest.raises(DatasetError, match="no episodes"):
        build_macro_dataset([], [])
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError):
        MacroActionDataset.load(bad)
