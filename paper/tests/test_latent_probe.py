"""Length units and the policy's latent usage (paper.probes.latent, its script)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDict
from tiny_runs import tiny_decoder, tiny_sac_config
from torchrl.data import LazyTensorStorage, ReplayBuffer

from easrl.agents.sac import latest_transitions
from easrl.decoders.simple import ActionRepeatDecoder, RawChunkDecoder
from easrl.train.trainer import Trainer
from paper.probes.latent import decoded_lengths, edge_fraction, latent_usage, length_by_unit
from paper.probes.records import load_probe_entries

ROOT = Path(__file__).resolve().parents[2]


def test_only_the_repeat_unit_moves_the_length():
    decoder = ActionRepeatDecoder(action_dim=2, max_repeat=8)
    profile = length_by_unit(decoder, values=(-3.0, 0.0, 3.0), samples=32)
    assert sorted(profile) == [0, 1, 2]
    repeat = profile[2]
    assert repeat[-3.0] < repeat[0.0] < repeat[3.0]
    assert repeat[-3.0] == pytest.approx(1 + round(torch.sigmoid(torch.tensor(-3.0)).item() * 7))
    for unit in (0, 1):  # the action units leave the length alone
        assert len(set(profile[unit].values())) == 1


def test_decoded_lengths_keep_the_batch_shape():
    lengths = decoded_lengths(RawChunkDecoder(action_dim=2, chunk_length=3), torch.zeros(4, 5, 6))
    assert lengths.shape == (4, 5) and lengths.dtype == torch.float32 and bool((lengths == 3).all())


def test_edge_fraction_is_rare_under_the_prior_and_one_at_the_corners():
    prior = torch.randn(20000, 3, generator=torch.Generator().manual_seed(0))
    assert float(edge_fraction(prior, -3.0, 3.0).max()) < 0.03  # P(|N(0,1)| > 2.4) = 0.016
    corners = torch.sign(torch.randn(100, 3)) * 2.9
    assert edge_fraction(corners, -3.0, 3.0).tolist() == [1.0, 1.0, 1.0]
    shifted = torch.full((10, 1), 0.5)  # box [0, 1]: centre 0.5, never near an edge
    assert edge_fraction(shifted, 0.0, 1.0).tolist() == [0.0]


@pytest.mark.parametrize(
    "call",
    [
        lambda: length_by_unit(ActionRepeatDecoder(1, 4), samples=0),
        lambda: length_by_unit(ActionRepeatDecoder(1, 4), values=()),
        lambda: edge_fraction(torch.zeros(2, 2), 1.0, -1.0),
        lambda: edge_fraction(torch.zeros(2, 2), -1.0, 1.0, edge=1.5),
    ],
)
def test_bad_arguments_are_refused(call):
    with pytest.raises(ValueError):
        call()


def test_latest_transitions_follow_the_writer_around_a_full_buffer():
    buffer = ReplayBuffer(storage=LazyTensorStorage(4))
    with pytest.raises(ValueError, match="0 transitions"):
        latest_transitions(buffer, 2)
    buffer.extend(TensorDict({"x": torch.arange(3.0)}, [3]))
    assert latest_transitions(buffer, 10)["x"].tolist() == [0.0, 1.0, 2.0]
    buffer.extend(TensorDict({"x": torch.arange(3.0, 10.0)}, [7]))  # wraps: holds 6..9
    assert latest_transitions(buffer, 3)["x"].tolist() == [7.0, 8.0, 9.0]


def test_script_reads_a_trained_runs_checkpoint(tmp_path):
    cfg = tiny_sac_config(steps=96, checkpoint_every=96)
    Trainer(cfg, tmp_path / "run", tiny_decoder()).train()
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "paper" / "scripts" / "latent_probe.py"),
            str(tmp_path / "run"),
            "units=2",
            "samples=16",
            f"out={tmp_path / 'probes.json'}",
            "json=true",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["box"] == [-1.0, 1.0] and result["env_steps"] >= 96
    assert len(result["units"]) == 2
    assert all(0.0 <= row["policy_at_edge"] <= 1.0 for row in result["units"])
    assert result["policy_length_mean"] == 3.0 == result["prior_length_mean"]  # raw 3-step chunks
    (entry,) = load_probe_entries(tmp_path / "probes.json")
    assert entry["probe"] == "latent" and entry["run"]["env"] == "ContinuousWorld-DownOnly"
    assert entry["result"]["policy_length_mean"] == 3.0
    assert entry["commands"] == [
        "python paper/scripts/latent_probe.py <run> units=2 samples=16 json=true"
    ]


def test_latent_usage_ranks_the_length_unit_first():
    from torchrl.data import Bounded

    from easrl.agents.sac import make_sac
    from easrl.config import SACConfig

    decoder = ActionRepeatDecoder(action_dim=2, max_repeat=8)  # unit 2 sets the length
    agent = make_sac({"observation": 4}, Bounded(-3.0, 3.0, shape=(3,)), SACConfig(hidden=[8]))
    states = TensorDict({"observation": torch.randn(50, 4)}, [50])
    usage = latent_usage(agent.actor, decoder, states, -3.0, 3.0, units=2, samples=32)
    assert usage["states"] == 50 and [u["unit"] for u in usage["units"]][0] == 2
    assert usage["units"][0]["length_at"]["-3.0"] < usage["units"][0]["length_at"]["3.0"]
    assert 1.0 <= usage["policy_length_mean"] <= 8.0 and usage["box"] == [-3.0, 3.0]
    json.dumps(usage)  # JSON-ready for the probe record


def test_a_missing_run_is_named_without_a_traceback(tmp_path):
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "paper" / "scripts" / "latent_probe.py"),
            str(tmp_path / "nope"),
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert "does not exist" in out.stderr and "nope" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and out.stderr.startswith("error: ")
