"""Tests for paper.probes.ceiling (the expert acting through a decoder) and its script."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

import paper.probes.ceiling as ceiling
from easrl.decoders.base import save_decoder
from easrl.decoders.favae import FAVAEDecoder
from easrl.envs.fetch import _gym
from easrl.envs.fetch_experts import make_fetch_expert
from easrl.errors import SpecMismatchError
from paper.probes.ceiling import (
    _plan,
    _SimSnapshot,
    ceiling_rollout,
    decoded_action_range,
    decoder_ceiling,
    wilson_interval,
)
from paper.probes.ceiling_record import format_ceiling


def tiny_decoder(action_dim: int = 4, max_length: int = 12) -> FAVAEDecoder:
    torch.manual_seed(0)
    return FAVAEDecoder(action_dim, max_length, units=[2, 1], channels=8, hidden=16).eval()


@pytest.fixture
def pick_and_place():
    """A raw FetchPickAndPlace env with its snapshot helper and expert; closed afterwards."""
    env = _gym().make("FetchPickAndPlace-v4")
    raw = env.unwrapped
    yield env, raw, _SimSnapshot(raw.model, raw.data), make_fetch_expert("FetchPickAndPlace-v4")
    env.close()


def test_planning_leaves_the_simulation_untouched(pick_and_place) -> None:
    """A plan is simulated and undone: executing it afterwards reproduces it exactly."""
    env, raw, snapshot, expert = pick_and_place
    obs, _ = env.reset(seed=4)
    before = obs["observation"].copy()
    plan = _plan(raw, snapshot, expert, obs, 8, horizon=20)
    assert plan.shape == (8, 4)
    np.testing.assert_array_equal(raw._get_obs()["observation"], before)
    replayed = []
    for action in plan:
        replayed.append(expert.act(*ceiling._obs_tensors(obs))[0])
        obs, *_ = raw.step(action.numpy().astype(np.float64))
    torch.testing.assert_close(torch.stack(replayed).clamp(-1, 1), plan)


def test_phase_plans_end_where_the_expert_switches_phase(pick_and_place) -> None:
    env, raw, snapshot, expert = pick_and_place
    obs, _ = env.reset(seed=1)
    plan = _plan(raw, snapshot, expert, obs, "phase", horizon=50)
    phases = []
    for action in plan:
        phases.append(int(expert.act(*ceiling._obs_tensors(obs))[1]))
        obs, *_ = raw.step(action.numpy().astype(np.float64))
    assert len(set(phases)) == 1 and 1 <= len(plan) < 50
    assert int(expert.act(*ceiling._obs_tensors(obs))[1]) != phases[0]


@pytest.mark.parametrize("chunk", ["phase", 5])
def test_raw_chunks_reproduce_the_expert(chunk) -> None:
    """Replanning at chunk boundaries keeps the deterministic expert's success."""
    out = ceiling_rollout("FetchPickAndPlace", None, seed=2, chunk=chunk, through="raw")
    assert out["success"] is True
    assert out["n_macros"] >= 3 and out["macro_length"] == pytest.approx(out["plan_length"])
    assert "mse" not in out


def test_rollout_through_a_decoder_reports_error_and_lengths() -> None:
    dec = tiny_decoder()
    out = ceiling_rollout("FetchReach", dec, seed=0, chunk=5, through="encoded")
    assert isinstance(out["success"], bool) and out["mse"] >= 0
    assert 1 <= out["macro_length"] <= dec.max_length
    # the decoder decides the executed length: 50 steps in n_macros chunks
    assert out["n_macros"] * out["macro_length"] == pytest.approx(50)


def test_fitted_latents_match_plans_at_least_as_well_as_encoded_ones(monkeypatch) -> None:
    dec = tiny_decoder()
    plan = torch.tensor([[1.0, -1.0, 0.5, 1.0]] * 6)
    _, mse_encoded = ceiling._through_decoder(dec, plan, 3.0, fit=False)
    monkeypatch.setattr(ceiling, "FIT_STEPS", 60)
    _, mse_fitted = ceiling._through_decoder(dec, plan, 3.0, fit=True)
    assert mse_fitted < mse_encoded


def test_latents_stay_in_the_policy_box() -> None:
    dec = tiny_decoder()
    seq = torch.zeros(1, dec.max_length, 6)
    seq[..., 4] = 1.0
    z = ceiling._fit_latent(dec, seq, torch.full((1, dec.latent_dim), 10.0), 0.5, steps=5)
    assert z.abs().max() <= 0.5


def test_bad_arguments_say_what_is_wrong() -> None:
    with pytest.raises(ValueError, match="through must be one of"):
        ceiling_rollout("FetchReach", None, seed=0, through="decoded")
    with pytest.raises(ValueError, match="chunk must be 'phase' or a positive int"):
        ceiling_rollout("FetchReach", None, seed=0, chunk=0, through="raw")
    with pytest.raises(SpecMismatchError, match="needs a decoder with an encoder"):
        ceiling_rollout("FetchReach", None, seed=0, through="encoded")
    with pytest.raises(SpecMismatchError, match="Fetch actions have 4 channels"):
        ceiling_rollout("FetchReach", tiny_decoder(action_dim=2), seed=0)


def test_decoder_ceiling_rows_and_table() -> None:
    rows = decoder_ceiling(
        tiny_decoder(), ["FetchReach"], ["phase", 4], n_episodes=2, through=("raw", "encoded")
    )
    assert [(r["chunk"], r["through"]) for r in rows] == [
        ("phase", "raw"),
        ("phase", "encoded"),
        ("4", "raw"),
        ("4", "encoded"),
    ]
    assert rows[0]["success"] == 1.0 and rows[0]["ci_low"] < 1.0 == rows[0]["ci_high"]
    assert "mse" in rows[1] and "mse" not in rows[0]
    table = format_ceiling(rows)
    assert table.count("\n") == 5 and "| FetchReach | 4 | encoded |" in table


def test_action_range_sees_a_narrow_channel() -> None:
    dec = tiny_decoder()
    with torch.no_grad():  # the last conv's bias dominates channel 0: a collapsed channel
        dec.model.out[-1].weight[0].zero_()
        dec.model.out[-1].bias[0] = 0.1
    r = decoded_action_range(dec, n=256)
    assert r["high"][0] - r["low"][0] < 1e-5
    assert r["high"][1] > r["low"][1]
    assert 1 <= r["length_low"] <= r["length_high"] <= dec.max_length
    assert 1 <= r["length_mean"] <= dec.max_length and 0.0 <= r["length_short"] <= 1.0


def test_wilson_interval() -> None:
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    low, high = wilson_interval(10, 20)
    assert low < 0.5 < high
    with pytest.raises(ValueError):
        wilson_interval(0, 0)


def test_script_writes_and_replaces_its_entry(tmp_path: Path) -> None:
    """The script as a user runs it: its own process (Hydra's ConfigStore is per process, and
    the library's tests register a config group named ``env`` in theirs)."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    path = root / "paper" / "scripts" / "decoder_ceiling.py"
    printed: list[str] = []

    def main(argv: list[str]) -> int:
        out = subprocess.run(
            [sys.executable, str(path), *argv],
            capture_output=True,
            text=True,
            timeout=600,
            cwd=root,
        )
        printed.append(out.stdout)
        if out.returncode:
            raise SystemExit(out.stderr.strip().splitlines()[-1])
        return out.returncode

    save_decoder(tiny_decoder(), tmp_path / "dec.pt")
    out = tmp_path / "results" / "ceiling.json"
    args = [
        str(tmp_path / "dec.pt"),
        "env=[FetchReach]",
        "chunks=[3]",
        "through=[raw,encoded]",
        "episodes=1",
        "progress=false",
        f"out={out}",
    ]
    assert main(args) == 0
    assert main(args) == 0  # a rerun replaces the rows it measures again
    entries = json.loads(out.read_text())
    assert len(entries) == 1 and entries[0]["decoder"] == "dec.pt"
    assert entries[0]["units"] == [2, 1] and len(entries[0]["rows"]) == 2
    assert len(entries[0]["commands"]) == 1
    assert entries[0]["commands"] == [
        f"python paper/scripts/decoder_ceiling.py {tmp_path / 'dec.pt'} 'env=[FetchReach]' "
        f"'chunks=[3]' 'through=[raw,encoded]' episodes=1 progress=false out={out}"
    ]
    # another measure of the same decoder adds its rows and keeps the earlier ones
    more = [*args[:3], "through=[fitted]", *args[4:]]
    assert main(more) == 0
    entry = json.loads(out.read_text())[0]
    assert [r["through"] for r in entry["rows"]] == ["raw", "encoded", "fitted"]
    assert len(entry["commands"]) == 2
    # a second decoder is added after it; measuring the first again keeps that order
    save_decoder(tiny_decoder(max_length=8), tmp_path / "other.pt")
    assert main([str(tmp_path / "other.pt"), *args[1:]]) == 0
    assert main(args) == 0
    assert [e["decoder"] for e in json.loads(out.read_text())] == ["dec.pt", "other.pt"]
    printed_text = "".join(printed)
    assert "| FetchReach | 3 | raw |" in printed_text and "commandable actions" in printed_text
    with pytest.raises(SystemExit, match="chunks entry 'zero': use 'phase' or a length >= 1"):
        main([str(tmp_path / "dec.pt"), "chunks=[zero]"])
