"""The decoder interface, the simple baseline decoders and their checkpoint format."""

import pytest
import torch

from easrl.checkpoint import atomic_save, safe_load
from easrl.decoders.base import lengths_from_on_off, load_decoder, save_decoder
from easrl.decoders.simple import ActionRepeatDecoder, ConstantChunkDecoder, RawChunkDecoder
from easrl.errors import CheckpointError, SpecMismatchError


def test_lengths_from_on_off():
    on = torch.tensor([[1.0, 1.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [1.0, 1.0, 1.0, 1.0]])
    assert lengths_from_on_off(on, 1 - on).tolist() == [3, 1, 4]
    # batched leading dims
    assert lengths_from_on_off(on.expand(2, 3, 4), 1 - on.expand(2, 3, 4)).shape == (2, 3)


def test_raw_chunk_decoder_clips_and_keeps_shape():
    dec = RawChunkDecoder(action_dim=2, chunk_length=3, action_low=[-1.0, -0.5], action_high=1.0)
    z = torch.randn(4, 5, 6) * 10
    actions, length = dec.decode(z)
    assert actions.shape == (4, 5, 3, 2) and length.shape == (4, 5)
    assert (actions[..., 1] >= -0.5).all() and (actions <= 1).all()
    assert (length == 3).all()


def test_action_repeat_lengths_cover_range():
    dec = ActionRepeatDecoder(action_dim=4, max_repeat=10)
    z = torch.zeros(21, 5)
    z[:, 4] = torch.linspace(-30, 30, 21)
    actions, length = dec.decode(z)
    assert length.min() == 1 and length.max() == 10
    assert (length[1:] >= length[:-1]).all()
    assert torch.equal(actions[:, 0], actions[:, -1])


def test_wrong_latent_size_is_clear():
    dec = RawChunkDecoder(action_dim=2, chunk_length=3)
    with pytest.raises(SpecMismatchError, match="latents of size 6"):
        dec.decode(torch.zeros(2, 5))


@pytest.mark.parametrize(
    "decoder",
    [
        RawChunkDecoder(action_dim=4, chunk_length=5),
        ActionRepeatDecoder(action_dim=2, max_repeat=7, action_low=-2.0, action_high=2.0),
        ConstantChunkDecoder(torch.rand(6, 3) * 2 - 1, length=4, latent_dim=2),
    ],
)
def test_checkpoint_round_trip(tmp_path, decoder):
    path = tmp_path / "dec.pt"
    save_decoder(decoder, path, meta={"note": "test"})
    loaded = load_decoder(path)
    assert type(loaded) is type(decoder)
    assert loaded.checkpoint_meta == {"note": "test"}
    z = torch.randn(8, decoder.latent_dim)
    for a, b in zip(decoder.decode(z), loaded.decode(z)):
        assert torch.equal(a, b)


def test_checkpoint_errors(tmp_path):
    path = tmp_path / "dec.pt"
    save_decoder(RawChunkDecoder(action_dim=4, chunk_length=5), path)
    with pytest.raises(SpecMismatchError, match="size 4.*size 2"):
        load_decoder(path, expected_action_dim=2)
    ckpt = safe_load(path)
    ckpt["kind"] = "nonexistent"
    atomic_save(ckpt, tmp_path / "unknown.pt")
    with pytest.raises(CheckpointError, match="unknown kind"):
        load_decoder(tmp_path / "unknown.pt")
    ckpt = safe_load(path)
    ckpt["config"]["chunk_length"] = 6
    ckpt["state_dict"]["action_low"] = torch.zeros(3)
    atomic_save(ckpt, tmp_path / "edited.pt")
    with pytest.raises(CheckpointError, match="do not fit"):
        load_decoder(tmp_path / "edited.pt")
    atomic_save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="format"):
        load_decoder(tmp_path / "other.pt")


def _edited(tmp_path, decoder, edit) -> str:
    """A checkpoint of ``decoder`` whose dict ``edit`` changed (re-saved, so the hash fits)."""
    path = tmp_path / "dec.pt"
    save_decoder(decoder, path)
    ckpt = safe_load(path)
    edit(ckpt)
    atomic_save(ckpt, tmp_path / "edited.pt")
    return str(tmp_path / "edited.pt")


def _favae():
    from easrl.decoders.favae import FAVAEDecoder

    return FAVAEDecoder(action_dim=2, max_length=6, units=[2, 1], channels=4, hidden=8)


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda c: c.update(kind=["favae"]), "kind of type list"),
        (lambda c: c["config"].update(max_length=10**9), r"'max_length'=1000000000 is not a size"),
        (lambda c: c["config"].update(units=[2, 10**7]), r"'units'=\[2, 10000000\] is not a size"),
        (lambda c: c["config"].update(units=[1] * 100), "has 100 ladders"),
        (lambda c: c["config"].update(hidden=True), "'hidden'=True is not a size"),
        (lambda c: c["config"].update(evil="x"), r"arguments \['evil'\] that FAVAEDecoder"),
        (lambda c: c["config"].update(mean=torch.zeros(2)), "'mean' is a Tensor"),
        (lambda c: c.update(config=[1, 2]), "'config' must be a dict"),
        (lambda c: c.update(state_dict={"w": [1.0]}), "must map names to tensors"),
    ],
)
def test_config_is_validated_before_building(tmp_path, edit, message):
    with pytest.raises(CheckpointError, match=message):
        load_decoder(_edited(tmp_path, _favae(), edit))


def test_oversized_config_is_refused_before_allocating(tmp_path):
    """Sizes within the limits whose product is huge (the real build would need ~2.7 TB)
    are caught by the dry build on the meta device, quickly and without memory."""

    def grow(ckpt):
        ckpt["config"].update(max_length=10_000, channels=4096, hidden=16_384)

    path = _edited(tmp_path, _favae(), grow)
    rng = torch.get_rng_state()
    with pytest.raises(CheckpointError, match=r"weights do not fit its config \(.*file"):
        load_decoder(path)
    assert torch.equal(rng, torch.get_rng_state()), "the dry build must not draw random numbers"


def test_valid_favae_round_trip_keeps_rng(tmp_path):
    decoder = _favae()
    path = tmp_path / "favae.pt"
    save_decoder(decoder, path)
    torch.manual_seed(3)
    loaded = load_decoder(path)
    after_load = torch.rand(1)
    torch.manual_seed(3)
    type(decoder)(**decoder.config())  # what loading did before the checks existed
    assert torch.equal(after_load, torch.rand(1)), "loading must draw exactly what it used to"
    z = torch.randn(4, decoder.latent_dim)
    assert torch.equal(decoder.decode(z)[0], loaded.decode(z)[0])


def test_flipped_weight_bytes_refuse_the_decoder(tmp_path):
    decoder = _favae()
    path = tmp_path / "favae.pt"
    save_decoder(decoder, path)
    name, weights = max(decoder.state_dict().items(), key=lambda kv: kv[1].numel())
    data = bytearray(path.read_bytes())
    start = data.index(weights.numpy().tobytes()[:32])
    data[start : start + 64] = bytes(b ^ 0xFF for b in data[start : start + 64])
    path.write_bytes(bytes(data))
    tampered = torch.load(path, weights_only=True)["state_dict"][name]
    assert not torch.equal(tampered, weights), "the flip must reach the weights"
    with pytest.raises(CheckpointError, match=r"favae\.pt' is corrupt: its content does not"):
        load_decoder(path)
