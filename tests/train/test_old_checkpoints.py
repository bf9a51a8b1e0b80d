"""Checkpoints and run configs written before the ``algo`` groups: upgraded once, then loaded."""

import pytest
import torch
from tiny_runs import tiny_decoder, tiny_ppo_config, tiny_sac_config

from easrl.checkpoint import safe_load
from easrl.config import config_from_dict, flat_algo_keys, to_plain, upgrade_config
from easrl.train.builders import make_run
from easrl.train.checkpointing import restore_run
from easrl.train.loop import train

NEWER_THAN_THE_FLAT_LAYOUT = {("critic", "decode_horizon"), ("demos", "bc_fused")}
"""Settings added after the groups: a flat-layout config has none of them (their defaults)."""


def _as_before_the_groups(config: dict) -> dict:
    """``config`` in the flat layout older checkpoints hold (``algo.prior: learned``)."""
    algo = dict(config["algo"])
    inverse = {where: old for old, where in flat_algo_keys(algo["name"]).items()}
    flat = {}
    for key, value in algo.items():
        if isinstance(value, dict):
            for name, inner in value.items():
                if (key, name) not in NEWER_THAN_THE_FLAT_LAYOUT:
                    flat[inverse[(key, name)]] = inner
        else:
            flat[key] = value
    return {**config, "algo": flat}


def _without_newer_settings(config: dict) -> dict:
    algo = {
        key: {n: v for n, v in value.items() if (key, n) not in NEWER_THAN_THE_FLAT_LAYOUT}
        if isinstance(value, dict)
        else value
        for key, value in config["algo"].items()
    }
    return {**config, "algo": algo}


@pytest.mark.parametrize("make_cfg", [tiny_sac_config, tiny_ppo_config])
def test_upgrade_undoes_the_flat_layout_for_every_setting(make_cfg):
    plain = to_plain(make_cfg())
    old = _as_before_the_groups(plain)
    assert not any(isinstance(v, dict) for v in old["algo"].values())  # really flat
    assert upgrade_config(old) == _without_newer_settings(plain)
    assert to_plain(config_from_dict(old)) == plain  # the newer settings at their defaults


def test_an_old_checkpoint_resumes_and_restores(tmp_path):
    cfg = tiny_sac_config(steps=96)
    cfg.algo.prior.kind, cfg.algo.schedule.utd_ratio = "standard", 0.5
    train(make_run(cfg, tmp_path / "run", tiny_decoder()))
    path = tmp_path / "run" / "checkpoint.pt"
    ckpt = safe_load(path)
    ckpt["config"] = _as_before_the_groups(ckpt["config"])
    assert ckpt["config"]["algo"]["prior"] == "standard"
    torch.save(ckpt, tmp_path / "old.pt")  # a new file: the loaded one may be memory-mapped
    (tmp_path / "old.pt").replace(path)

    restored = restore_run(path)  # the config is rebuilt from the flat entry
    assert restored.cfg.algo.prior.kind == "standard"
    assert restored.cfg.algo.schedule.utd_ratio == 0.5
    assert restored.progress.env_steps >= 96

    longer = tiny_sac_config(steps=192)
    longer.algo.prior.kind, longer.algo.schedule.utd_ratio = "standard", 0.5
    summary = train(make_run(longer, tmp_path / "run", tiny_decoder()))  # resumes the folder
    assert summary["resumed"] == 1 and summary["env_steps"] >= 192
