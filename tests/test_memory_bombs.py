"""Tiny files that ask for huge memory: refused in one line before anything is allocated."""

import pytest
import torch

import easrl.decoders.base as decoder_base
from easrl.checkpoint import CONTENT_HASH_KEY, atomic_save, check_tensor_sizes, safe_load
from easrl.decoders import load_decoder, save_decoder
from easrl.decoders.favae import FAVAEDecoder
from easrl.demos.dataset import load_action_episodes
from easrl.errors import CheckpointError, DatasetError

BIG = 2**26  # 256 MB of float32 behind one stored value


def _broadcast(shape, dtype=torch.float32):
    """A stride-0 view: one stored value, ``shape`` logical elements."""
    return torch.zeros(1, dtype=dtype).expand(*shape)


def test_a_bogus_hash_entry_does_not_make_the_hash_check_materialise_tensors(tmp_path):
    path = tmp_path / "checkpoint.pt"
    torch.save(
        {"format": "easrl.train/1", "w": _broadcast([BIG]), CONTENT_HASH_KEY: "sha256:0"}, path
    )
    assert path.stat().st_size < 4096
    with pytest.raises(CheckpointError) as err:
        safe_load(path)
    msg = str(err.value)
    assert "beyond the data the file holds" in msg and str(path) in msg and "\n" not in msg


def test_a_tiny_decoder_file_whose_config_builds_a_huge_model_is_refused(tmp_path):
    config = dict(action_dim=4, max_length=10, units=[4096, 4096, 4096], hidden=4096)
    with torch.device("meta"):
        probe = FAVAEDecoder(**config)
    count = sum(v.numel() for v in probe.state_dict().values())
    assert count > decoder_base.MAX_DECODER_PARAMETERS
    state = {k: _broadcast(v.shape, v.dtype) for k, v in probe.state_dict().items()}
    path = tmp_path / "decoder.pt"
    torch.save(
        {
            "format": "easrl.decoder/1",
            "kind": "favae",
            "config": config,
            "state_dict": state,
            "action_spec": {"shape": [4], "low": [-1.0] * 4, "high": [1.0] * 4},
            "meta": {},
        },
        path,
    )
    assert path.stat().st_size < 64 * 1024
    with pytest.raises(CheckpointError, match="beyond the data the file holds"):
        load_decoder(path)


def test_the_weight_count_a_config_implies_is_checked_on_the_meta_device(tmp_path, monkeypatch):
    path = tmp_path / "decoder.pt"
    save_decoder(FAVAEDecoder(action_dim=2, max_length=6, units=[2, 1]), path)
    assert load_decoder(path).latent_dim == 3
    monkeypatch.setattr(decoder_base, "MAX_DECODER_PARAMETERS", 100)
    with pytest.raises(CheckpointError) as err:
        load_decoder(path)
    assert "more than the 100 a decoder may have" in str(err.value) and "\n" not in str(err.value)


def test_a_2kb_pt_demo_file_asking_for_gigabytes_is_refused(tmp_path):
    path = tmp_path / "demos.pt"
    torch.save(
        {"action": _broadcast([BIG, 4]), "episode": torch.zeros(1, dtype=torch.int64).expand(BIG)},
        path,
    )
    assert path.stat().st_size < 2048
    with pytest.raises(DatasetError) as err:
        load_action_episodes(path)
    assert str(path) in str(err.value) and "beyond the data the file holds" in str(err.value)


def test_real_files_and_small_broadcasts_still_load(tmp_path):
    from torchrl.data import Bounded

    spec = Bounded(-1.0, 1.0, shape=(2,))  # TorchRL bounds may be small expanded views
    state = {"low": spec.space.low, "w": torch.randn(3, 4), "b": torch.zeros(1).expand(16)}
    back = safe_load(atomic_save(state, tmp_path / "ok.pt"))
    assert torch.equal(back["w"], state["w"]) and back["b"].shape == (16,)
    assert check_tensor_sizes(back, "ok.pt") <= 64
