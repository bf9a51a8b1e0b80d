"""``total_env_steps`` means env steps (issue 46, item 7).

The collector takes whole batches of ``algo.frames_per_batch`` decisions; the batch that
crosses the budget is cut after the decision that reaches it (:func:`_cut_to_budget`).
Before, a 1000-step budget with ``frames_per_batch=768`` ran 1536 env steps.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from tiny_runs import tiny_decoder, tiny_ppo_config, tiny_sac_config

from easrl.config import TrainConfig
from easrl.train.builders import make_run
from easrl.train.loop import _cut_to_budget, train


def _ppo(total: int) -> TrainConfig:
    return tiny_ppo_config(total, eval_every=0, eval_episodes=1)


def test_primitive_run_stops_at_the_budget(tmp_path, capsys):
    """16-decision batches on 2 envs, budget 40: was 48 env steps (3 whole batches)."""
    summary = train(make_run(_ppo(40), tmp_path / "run"))
    assert summary["env_steps"] == 40 and summary["policy_steps"] == 40
    assert summary["updates"] == 3  # the cut batch (8 decisions) still trains
    assert "[easrl] ran" not in capsys.readouterr().out


def test_macro_run_stops_within_one_decision_per_env(tmp_path):
    """3-step chunks on 2 envs, 8 decisions (24 env steps) a batch, budget 100: was 120."""
    summary = train(
        make_run(tiny_sac_config(steps=100, checkpoint_every=0), tmp_path / "r", tiny_decoder())
    )
    assert 100 <= summary["env_steps"] < 100 + 2 * 3
    assert summary["env_steps"] == 102 and summary["policy_steps"] == 34


def test_a_batch_within_the_budget_is_left_whole():
    batch = TensorDict(
        {("next", "chunk_length"): torch.full((2, 4, 1), 3)}, [2, 4], names=[None, "time"]
    )
    assert _cut_to_budget(batch, 24) is batch and _cut_to_budget(batch, 100) is batch
    assert _cut_to_budget(batch, 7).shape == (2, 2)  # 6 after one step, 12 after two
    assert _cut_to_budget(batch, 6).shape == (2, 1)
