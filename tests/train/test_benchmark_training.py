"""The training-throughput benchmark compares the Fetch preset with plain SAC+HER."""

from __future__ import annotations

from benchmarks import training as bench


def test_the_latent_arm_is_the_fetch_preset_with_a_learned_prior_and_updates_per_decision():
    cfg = bench.compose_config(
        ["experiment=fetch_pick_and_place_prior", "env=FetchPickAndPlace", "action_space=latent"]
    )
    assert cfg.algo.prior.kind == "learned" and not cfg.algo.critic.kl_in_target
    assert cfg.action_space.min_macro_length == 3 and float(cfg.algo.demos.fraction) == 0.5
    assert float(cfg.algo.demos.bc_weight) == 1.0 and cfg.algo.demos.bc_target == "steps"
    assert (cfg.algo.schedule.utd_basis, float(cfg.algo.schedule.utd_ratio)) == ("decisions", 2.0)
    assert cfg.total_env_steps == 200_000


def test_the_primitive_arm_is_plain_sac_her_whatever_the_preset():
    cfg = bench.compose_config(
        [
            "experiment=fetch_pick_and_place_prior",
            "env=FetchPickAndPlace",
            "action_space=primitive",
            *bench.PRIMITIVE_OVERRIDES,
        ]
    )
    plain = bench.compose_config(
        ["experiment=paper_fetch", "env=FetchPickAndPlace", "action_space=primitive"]
    )
    assert (
        cfg.algo.prior.kind == "none"
        and cfg.algo.prior.max_alpha is None
        and cfg.algo.critic.kl_in_target
    )
    assert cfg.action_space.min_macro_length == 1 and float(cfg.algo.demos.fraction) == 0.0
    assert float(cfg.algo.demos.bc_weight) == 0.0
    for key in ("lr", "gamma", "tau", "batch_size", "hidden", "schedule"):
        assert cfg.algo[key] == plain.algo[key], key
    assert cfg.her == plain.her and cfg.her_k == plain.her_k
