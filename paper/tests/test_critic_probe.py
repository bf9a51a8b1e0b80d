"""The macro critic's length profile (paper.probes.critic, paper/scripts/critic_probe.py)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from config_helpers import sac_config
from tensordict import TensorDict
from tiny_runs import tiny_decoder, tiny_sac_config
from torchrl.data import Bounded

from easrl.agents.sac import make_sac
from easrl.decoders.simple import ActionRepeatDecoder
from easrl.train.trainer import Trainer
from paper.probes.critic import critic_length_profile
from paper.probes.records import load_probe_entries

ROOT = Path(__file__).resolve().parents[2]
SPEC = Bounded(-3.0, 3.0, shape=(3,))


def _macro_agent(q_init=None):
    return make_sac(
        {"observation": 4},
        SPEC,
        sac_config(hidden=[8], q_init=q_init),
        macro_decoder=ActionRepeatDecoder(action_dim=2, max_repeat=4),
        macro_only=True,
        precomputed_features=True,
    )


def test_profile_is_the_minimum_over_the_critics():
    agent = _macro_agent(q_init=-20.0)
    params = agent.loss.qvalue_network_params
    out_bias = [k for k in params.flatten_keys().keys() if k.endswith("bias")][-1]
    biases = params.flatten_keys()[out_bias]
    with torch.no_grad():
        biases[1].fill_(-30.0)  # the second critic is more pessimistic: the actor reads it
    states = TensorDict({"observation": torch.randn(16, 4)}, [16])
    profile = critic_length_profile(agent.loss, states, 2, 4, lengths=(1, 2, 3, 4))
    assert list(profile) == [1, 2, 3, 4]
    assert all(-31.5 < q < -28.5 for q in profile.values())


def test_profile_refuses_what_it_cannot_score():
    states = TensorDict({"observation": torch.randn(4, 4)}, [4])
    latent_critic = make_sac({"observation": 4}, SPEC, sac_config(hidden=[8]))
    with pytest.raises(ValueError, match="critic.input=macro"):
        critic_length_profile(latent_critic.loss, states, 2, 4)
    with pytest.raises(ValueError, match=r"lengths must lie in 1\.\.4"):
        critic_length_profile(_macro_agent().loss, states, 2, 4, lengths=(0, 5))
    with pytest.raises(ValueError, match="summed_action must have 2 entries"):
        critic_length_profile(_macro_agent().loss, states, 2, 4, (1, 4), summed_action=[0.0])


def test_script_reads_a_trained_runs_checkpoint(tmp_path):
    cfg = tiny_sac_config(steps=96, checkpoint_every=96, critic_input="macro")
    Trainer(cfg, tmp_path / "run", tiny_decoder()).train()
    out = subprocess.run(
        [
            sys.executable,
            str(ROOT / "paper" / "scripts" / "critic_probe.py"),
            str(tmp_path / "run"),
            "lengths=[1,3]",
            "json=true",
            f"out={tmp_path / 'probes.json'}",
        ],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    )
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result["q_by_length"]) == {"1", "3"}
    assert all(isinstance(q, float) for q in result["q_by_length"].values())
    (entry,) = load_probe_entries(tmp_path / "probes.json")
    assert entry["probe"] == "critic" and entry["run"]["setting"] == "algo.critic_input=macro"
    assert entry["result"]["q_by_length"] == {str(k): q for k, q in result["q_by_length"].items()}
    assert entry["commands"] == [
        "python paper/scripts/critic_probe.py <run> 'lengths=[1,3]' json=true"
    ]
