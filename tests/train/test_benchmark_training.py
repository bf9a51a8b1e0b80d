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
    assert (cfg.algo.schedule.utd_basis, float(cfg.algo.schedule.utd_ratio)) == ("decisions", 1.0)
    assert cfg.total_env_steps == 200_000


def test_the_primitive_arm_is_sac_her_with_the_same_demos_and_bc():
    """``fetch_pick_and_place_demos``: the SAC+HER baseline's settings plus the latent preset's
    demo share and Q-filtered behaviour cloning (the Nair et al. recipe)."""
    cfg = bench.compose_config(
        ["experiment=fetch_pick_and_place_demos", "env=FetchPickAndPlace", "action_space=primitive"]
    )
    her = bench.compose_config(["experiment=fetch_pick_and_place_her", "env=FetchPickAndPlace"])
    latent = bench.compose_config(["experiment=fetch_pick_and_place_prior"])
    assert cfg.action_space.kind == "primitive" and cfg.algo.prior.kind == "none"
    assert (cfg.algo.schedule.utd_basis, float(cfg.algo.schedule.utd_ratio)) == ("env_steps", 1.0)
    assert float(cfg.algo.demos.fraction) == float(latent.algo.demos.fraction) == 0.5
    assert float(cfg.algo.demos.bc_weight) == float(latent.algo.demos.bc_weight) == 1.0
    assert cfg.algo.demos.bc_q_filter
    for key in ("lr", "gamma", "tau", "batch_size", "hidden", "schedule", "critic", "prior"):
        assert cfg.algo[key] == her.algo[key], key
    assert cfg.her == her.her and cfg.total_env_steps == her.total_env_steps == 200_000


def test_a_whole_run_scales_the_window_by_the_run_s_decisions_and_updates():
    window = {
        "env_steps": 3000,
        "decisions": 300,
        "collect_s": 0.6,
        "ms_per_update": 40.0,
        "utd_basis": "decisions",
        "utd_ratio": 2.0,
        "primitive": False,
    }
    run = bench.whole_run(window, 200_000, 5.0, step_ms=0.1)
    assert run["decisions"] == 40_000 and run["updates"] == 80_000
    assert abs(run["collect_ms_per_decision"] - 1.0) < 1e-9  # (600 - 3000 * 0.1) ms / 300
    assert abs(run["update_s"] - 3200.0) < 1e-6 and abs(run["collect_s"] - 60.0) < 1e-6
    primitive = {
        **window,
        "decisions": 3000,
        "utd_basis": "env_steps",
        "utd_ratio": 1.0,
        "primitive": True,
    }
    prim = bench.whole_run(primitive, 200_000, 5.0, step_ms=0.1)
    assert prim["decisions"] == prim["updates"] == 200_000  # a primitive decision is one step
    assert run["env_steps_per_s"] / prim["env_steps_per_s"] > 2.0
