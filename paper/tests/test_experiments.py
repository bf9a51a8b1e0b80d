"""Tests for paper.experiments: each experiment's table and its verdicts against the paper's
finding, on fake sweeps collected and rendered as the scripts do."""

from __future__ import annotations

import json
from pathlib import Path

import yaml
from fake_runs import SEEDS, rendered, rendered_after_appending, write_sweep

from paper.report import EXPERIMENTS, collect, render
from paper.runs import read_csv


def test_search_compares_arms_at_equal_budget(tmp_path):
    """Runs at two budgets are separate rows, and EASRL meets each baseline at its own."""
    jobs = [
        dict(space=space, seed=s, total=total, success=(0.0, sr))
        for space, total, sr in (
            ("latent", 300_000, 0.0),
            ("primitive", 300_000, 0.0),
            ("latent", 1_000_000, 0.9),
            ("primitive", 1_000_000, 0.1),
        )
        for s in SEEDS
    ]
    md = rendered(tmp_path, "paper_search", jobs)
    assert "| ppo | latent | 0.99 | 1.0 | none | - | 1000000 | 3 | 0.90 ± 0.00 |" in md
    assert "| ppo | latent | 0.99 | 1.0 | none | - | 300000 | 3 | 0.00 ± 0.00 |" in md
    assert (
        "At 1,000,000 env steps (gamma 0.99, reward scale 1.0), EASRL-PPO final eval success "
        "0.90 ± 0.00 (n=3) is higher "
        "than ppo/primitive 0.10 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert (
        "At 300,000 env steps (gamma 0.99, reward scale 1.0), EASRL-PPO final eval success "
        "0.00 ± 0.00 (n=3) is not "
        "distinguishable from ppo/primitive 0.00 ± 0.00 (n=3)"
    ) in md
    assert md.count("EASRL-PPO final eval success") == 2


def test_time_penalty_table_and_verdict(tmp_path):
    jobs = [dict(sparse=False, seed=s, macro=(20.0, 8.0 + i)) for i, s in enumerate(SEEDS)]
    jobs += [dict(sparse=True, seed=s, macro=(15.0 + i, 15.0 - i)) for i, s in enumerate(SEEDS)]
    old = write_sweep(tmp_path / "tp", ["experiment=paper_time_penalty"], jobs)
    constant = write_sweep(
        tmp_path / "tp_constant",
        ["experiment=paper_time_penalty", "env.time_penalty=1"],
        [
            dict(sparse=True, time_penalty=1.0, seed=s, macro=(18.0, 9.0 + i))
            for i, s in enumerate(SEEDS)
        ],
    )
    collect("paper_time_penalty", [old, constant], tmp_path / "results")
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    section = md.split("## " + EXPERIMENTS["paper_time_penalty"].title)[1].split("\n## ")[0]
    assert "train chunk length, first 25%" in section
    assert "| sparse reward | time penalty | budget (env steps) | seeds |" in section
    assert "| True | 0.0 | 300000 | 3 |" in section and "| True | 1.0 | 300000 | 3 |" in section
    at = "(300,000 env steps per run)"
    assert f"Distance penalty -|p - g| {at}: the training chunk length shrinks" in section
    assert f"No per-step penalty {at}: the training chunk length does not change" in section
    assert f"Constant penalty -1 {at}: the training chunk length shrinks" in section
    assert section.count("**agrees**") == 3
    assert (
        "At 300,000 env steps, between the arms, the change with the distance penalty "
        "-|p - g| is lower than the change without a per-step penalty"
    ) in section
    assert "At 300,000 env steps, between the arms, the change with the constant penalty" in section
    # a longer budget is its own set of arms, compared among themselves
    longer = [
        dict(sparse=True, seed=s, total=1_000_000, macro=(15.0, 5.0 - i))
        for i, s in enumerate(SEEDS)
    ]
    md = rendered_after_appending(tmp_path, "paper_time_penalty", "tp_1m", longer)
    section = md.split("## " + EXPERIMENTS["paper_time_penalty"].title)[1].split("\n## ")[0]
    assert "| True | 0.0 | 1000000 | 3 |" in section and "| True | 0.0 | 300000 | 3 |" in section
    assert (
        "No per-step penalty (1,000,000 env steps per run): the training chunk length shrinks"
    ) in section
    assert "At 1,000,000 env steps, between the arms" not in section  # no penalty arm there


def test_fetch_reach_table(tmp_path):
    jobs = [
        dict(
            env="FetchReach", algo="sac", space="latent", seed=s, total=200_000, success=(0.9, 1.0)
        )
        for s in SEEDS
    ]
    jobs += [
        dict(
            env="FetchReach",
            algo="sac",
            space="primitive",
            seed=s,
            total=200_000,
            success=(0.1, 0.85 if i == 0 else 0.5),
        )
        for i, s in enumerate(SEEDS)
    ]
    md = rendered(tmp_path, "paper_fetch", jobs)
    assert "| FetchReach | latent | 200000 | [4, 2, 1] | 1000 | 3 | 3/3 | 100000 ± 0 |" in md
    assert "| FetchReach | primitive | 200000 | - | - | 3 | 1/3 | 200000 (n=1) |" in md


def test_fetch_critic_ablation_gets_its_own_rows_and_verdicts(tmp_path):
    """Runs that set the critic ablation (``algo.clip_targets``, ``algo.q_init``) are kept
    apart from the preset's and named in the verdicts; without them the columns stay out."""
    ablation = {"clip_targets": True, "q_init": -20.0}
    jobs = [
        dict(env="FetchReach", algo="sac", space=space, seed=s, total=4000, algo_extra=extra)
        for space, extra in (("latent", None), ("latent", ablation), ("primitive", None))
        for s in SEEDS
    ]
    md = rendered(tmp_path, "paper_fetch", jobs)
    assert "| decoder epochs | TD targets clipped | critic init | seeds |" in md
    assert "| FetchReach | latent | 4000 | [4, 2, 1] | 1000 | True | -20.0 | 3 |" in md
    assert "| FetchReach | latent | 4000 | [4, 2, 1] | 1000 | False | default | 3 |" in md
    assert "| FetchReach | primitive | 4000 | - | - | False | default | 3 |" in md
    assert (
        "FetchReach at 4,000 env steps: EASRL-SAC (decoder [4, 2, 1] x 1000 epochs, "
        "TD targets clipped, critic init -20.0) final success"
    ) in md
    assert "FetchReach at 4,000 env steps: EASRL-SAC (decoder [4, 2, 1] x 1000 epochs) final" in md
    without = rendered(tmp_path / "preset", "paper_fetch", [j for j in jobs if not j["algo_extra"]])
    assert "| TD targets clipped |" not in without and "critic init -20" not in without
    assert "| FetchReach | latent | 4000 | [4, 2, 1] | 1000 | 3 |" in without


def test_goal_not_met_names_the_best_success(tmp_path):
    """Each decoder is its own row and goal line, all compared with the one SAC+HER arm."""
    pnp = dict(env="FetchPickAndPlace", algo="sac", seed=SEEDS[0], total=200_000)
    sweep = write_sweep(
        tmp_path / "pnp",
        ["experiment=paper_fetch"],
        [
            dict(pnp, space="latent", success=(0.3, 0.2)),
            dict(pnp, space="latent", success=(0.9, 0.85), decoder_units=(12, 8, 4)),
            dict(pnp, space="primitive", success=(0.1, 0.4), decoder_units=(12, 8, 4)),
        ],
    )
    collect("paper_fetch", [sweep], tmp_path / "results")
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    assert (
        "200,000 env steps), decoder [4, 2, 1] x 1000 epochs: **not met** in any of 1 "
        "run(s) (best eval success 0.30)"
    ) in md
    assert "200,000 env steps), decoder [12, 8, 4] x 1000 epochs: **met** in 1 of 1" in md
    assert md.count("| FetchPickAndPlace | primitive | 200000 | - | - | 1 |") == 1
    for units in ("[4, 2, 1]", "[12, 8, 4]"):
        assert (f"EASRL-SAC (decoder {units} x 1000 epochs) final success") in md


def test_beta_table_shows_each_decoder(tmp_path):
    jobs = []
    for beta, sr in ((0.1, 0.5), (10.0, 0.1)):
        dec = tmp_path / "artifacts" / f"favae-{beta}.pt"
        dec.parent.mkdir(exist_ok=True)
        dec.with_suffix(".json").write_text(
            json.dumps(
                {
                    "report": {
                        "capacity": [3.3, 0.02, 4.4],
                        "val": {
                            "kl_0": 4.0,
                            "kl_1": 0.57,
                            "kl_2": 4.6,
                            "mse": 0.0065,
                            "length_exact": 0.925,
                        },
                    }
                }
            )
        )
        jobs += [dict(beta=beta, seed=s, success=(0.0, sr), decoder_path=str(dec)) for s in SEEDS]
    md = rendered(tmp_path, "paper_beta", jobs)
    assert "| ContinuousWorld-WallGap | 0.1 | 300000 | 3 | 0.50 ± 0.00 |" in md
    assert "| ContinuousWorld-WallGap | 10.0 | 300000 | 3 | 0.10 ± 0.00 |" in md
    assert "[3.30, 0.02, 4.40] | [4.00, 0.57, 4.60] | 0.0065 | 0.925 |" in md
    assert (
        "ContinuousWorld-WallGap at 300,000 env steps, final eval success: best beta 0.1 "
        "(0.50); **agrees**"
    ) in md


def test_beta_0_1_tied_with_another_beta_is_inconclusive(tmp_path):
    jobs = [dict(beta=beta, seed=s, success=(0.0, 1.0)) for beta in (0.1, 1.0, 10.0) for s in SEEDS]
    jobs += [dict(beta=0.0, seed=s, success=(0.0, 0.2)) for s in SEEDS]
    md = rendered(tmp_path, "paper_beta", jobs)
    line = next(x for x in md.splitlines() if x.startswith("- ContinuousWorld-WallGap at"))
    assert "best beta 0.1 (1.00)" in line and "is level with it" in line
    assert line.endswith("**inconclusive**.") and "agrees" not in line


def test_transfer_matrix_and_verdict(tmp_path):
    jobs = []
    for demo, up_ok in (("ContinuousWorld-DownOnly", False), ("ContinuousWorld-DownAndUp", True)):
        for task in ("ContinuousWorld-DownOnly", "ContinuousWorld-DownAndUp"):
            needs_up = task == "ContinuousWorld-DownAndUp"
            for i, s in enumerate(SEEDS):
                sr = 0.9 + 0.05 * i if (up_ok or not needs_up) else 0.1 + 0.05 * i
                jobs.append(dict(env=task, demo_env=demo, seed=s, success=(0.0, sr)))
    md = rendered(tmp_path, "paper_transfer", jobs)
    assert "| decoder demos | DownOnly | DownAndUp (up) |" in md
    assert "| DownOnly | 0.95 ± 0.12 (n=3) | 0.15 ± 0.12 (n=3) |" in md
    assert "| DownAndUp | 0.95 ± 0.12 (n=3) | 0.95 ± 0.12 (n=3) |" in md
    assert (
        "DownAndUp task, final eval success: decoders whose demos hold upward moves "
        "0.95 ± 0.12 (n=3) are higher than decoders whose demos do not 0.15 ± 0.12 (n=3) "
        "(runs pooled over 1 and 1 demo sets): "
        "**agrees** with the paper"
    ) in md
    assert "DownOnly task, final eval success" in md and "consistent with the paper" in md
    # a longer budget is its own pair of tables and verdicts, not pooled with the first
    longer = [dict(job, total=500_000, success=(0.0, 0.5)) for job in jobs]
    md = rendered_after_appending(tmp_path, "paper_transfer", "longer", longer)
    assert "Final eval success at 500,000 env steps per run" in md
    assert "| DownOnly | 0.50 ± 0.00 (n=3) | 0.50 ± 0.00 (n=3) |" in md
    assert (
        "At 500,000 env steps, DownAndUp task, final eval success: decoders whose demos hold "
        "upward moves 0.50 ± 0.00 (n=3) are not distinguishable from"
    ) in md
    assert "At 300,000 env steps, DownAndUp task, final eval success" in md


def test_fetch_speed_verdict_when_both_arms_reach(tmp_path):
    jobs = [
        dict(
            env="FetchReach",
            algo="sac",
            space=space,
            seed=s,
            total=4000,
            success=(0.9 if space == "primitive" else 0.2, 1.0),
        )
        for space in ("latent", "primitive")
        for s in SEEDS
    ]
    md = rendered(tmp_path, "paper_fetch", jobs)
    assert (
        "FetchReach at 4,000 env steps: env steps to 0.8 success, EASRL-SAC 4000 ± 0 are "
        "higher than SAC+HER 2000 ± 0: **disagrees** with the paper."
    ) in md


def test_fetch_table_shows_best_success_and_late_chunk_length(tmp_path):
    """A run whose final eval is below its best shows both; the EASRL arm shows how long its
    executed macros were late in training (here 10 -> 2, last 25% about 3)."""
    jobs = [
        dict(
            env="FetchPickAndPlace",
            algo="sac",
            space="latent",
            seed=s,
            total=200000,
            success=(0.3, 0.1),
            macro=(10.0, 2.0),
        )
        for s in SEEDS
    ]
    md = rendered(tmp_path, "paper_fetch", jobs)
    assert "| best eval success | train chunk length, last 25% |" in md
    row = next(line for line in md.splitlines() if line.startswith("| FetchPickAndPlace |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[8:11] == ["0.10 ± 0.00", "0.30 ± 0.00", "3.0 ± 0.0"]


def _ladder_job(level, space, seed, final, first=0.0, total=200_000, batch=512, prior="none"):
    return dict(
        algo_extra={"frames_per_batch": batch, "prior": prior},
        env="ContinuousWorld-DownAndUp",
        space=space,
        seed=seed,
        total=total,
        success=(first, final),
        sparse=True,
        env_extra={"level": level, "physics": {"goal_fraction": 1.0}},
    )


def test_search_ladder_rows_per_level_level_column_and_figure(tmp_path):
    """runs.csv has a ``level`` column; the table has a row per level and action space with
    the runs that reached 0.9 and their median env steps; the figure is drawn."""
    jobs = [
        _ladder_job(level, space, s, final, first)
        for level, space, first, final in (
            (0, "latent", 0.95, 1.0),
            (0, "primitive", 0.5, 0.95),
            (3, "latent", 0.3, 0.9),
            (3, "primitive", 0.0, 0.1),
        )
        for s in SEEDS
    ]
    jobs += [_ladder_job(3, "latent", s, 0.5, batch=64) for s in SEEDS]
    jobs += [_ladder_job(3, "latent", s, 0.85, prior="learned") for s in SEEDS]
    md = rendered(tmp_path, "search_ladder", jobs)
    rows = (tmp_path / "results" / "search_ladder" / "runs.csv").read_text().splitlines()
    assert "level" in rows[0].split(",") and "action_space.name" in rows[0].split(",")
    level0 = "| 0 | goal 15% of the way, 200 steps |"
    assert f"{level0} latent | 200,000 env steps | 3 | 1.00 ± 0.00 |" in md
    assert "| 3/3 | 100,000 |" in md  # level 0 latent: reached 0.9 at the first evaluation
    assert f"{level0} primitive |" in md and "| 3/3 | 200,000 |" in md
    assert "| 0/3 | never |" in md  # level 3 primitive
    assert (
        "Level 3 at 200,000 env steps: EASRL-PPO final eval success 0.90 ± 0.00 (n=3) is higher "
        "than primitive PPO 0.10 ± 0.00 (n=3)."
    ) in md
    assert "| latent (64 decisions/batch) | 200,000 env steps | 3 | 0.50 ± 0.00 |" in md
    assert (
        "Level 3 at 200,000 env steps: EASRL-PPO (64 decisions/batch) final eval success "
        "0.50 ± 0.00 (n=3) is higher than primitive PPO"
    ) in md
    assert "| latent + learned prior | 200,000 env steps | 3 | 0.85 ± 0.00 |" in md
    assert (
        "every primitive PPO arm stays <= 0.2 (CIs apart): 3 (+ learned prior), 3 (**agrees** "
        "with the paper)."
    ) in md
    assert (tmp_path / "docs" / "results_search_ladder.png").stat().st_size > 1000


def test_search_ladder_says_plainly_when_no_level_shows_the_gap(tmp_path):
    jobs = [
        _ladder_job(level, space, s, final)
        for level, space, final in ((2, "latent", 0.4), (2, "primitive", 0.6))
        for s in SEEDS
    ]
    md = rendered(tmp_path, "search_ladder", jobs)
    assert "is not distinguishable from primitive PPO" not in md
    assert "is lower than primitive PPO 0.60 ± 0.00 (n=3)." in md
    assert "(CIs apart): none (**not confirmed**)." in md


def test_smdp_horizon_pairs_the_matched_arms(tmp_path):
    jobs = [
        dict(
            space="latent",
            seed=s,
            smdp=smdp,
            success=(0.0, final),
            algo_extra={"gamma": gamma},
            env_extra={"level": None},
        )
        for smdp, gamma, final in ((True, 0.999, 0.8), (False, 0.99, 0.2), (True, 0.99, 0.2))
        for s in SEEDS
    ]
    md = rendered(tmp_path, "smdp_horizon", jobs)
    assert "| ContinuousWorld-WallGap | - | True | 0.999 | 300000 | 3 | 0.80 ± 0.00 |" in md
    assert (
        "WallGap: gamma**k at 0.999 (matched horizon), final eval success 0.80 ± 0.00 (n=3), is "
        "higher than constant gamma at 0.99 0.20 ± 0.00 (n=3)."
    ) in md


def _pnp_job(space, prior, seed, final, *, env="FetchPickAndPlace", macro=(10.0, 4.0), **algo):
    """A run of the skill-prior experiment; ``algo`` adds SAC settings (an update schedule),
    which runs made before those keys existed do not have."""
    return dict(
        env=env,
        algo="sac",
        space=space,
        seed=seed,
        total=200_000,
        success=(0.1, final),
        macro=(1.0, 1.0) if space == "primitive" else macro,
        demo_env="FetchPickAndPlace",
        algo_extra={"prior": prior, **algo},
    )


def _pnp_rendered(tmp_path: Path, jobs: list[dict]) -> str:
    """The skill-prior experiment's section after collecting ``jobs`` as one sweep; a job's
    ``action_space`` entry adds keys to its run's ``action_space`` config (runs made before
    those keys existed do not have them)."""
    extras = [job.pop("action_space", {}) for job in jobs]
    sweep = write_sweep(tmp_path / "sweep", ["experiment=fetch_pick_and_place"], jobs)
    for i, extra in enumerate(extras):
        if not extra:
            continue
        run = sweep / f"{i}-job"
        config_file, metrics_file = run / ".hydra" / "config.yaml", run / "metrics.json"
        config = yaml.safe_load(config_file.read_text())
        config["action_space"].update(extra)
        config_file.write_text(yaml.safe_dump(config))
        metrics = json.loads(metrics_file.read_text())
        metrics["config"] = config
        metrics_file.write_text(json.dumps(metrics))
    collect("fetch_pick_and_place", [sweep], tmp_path / "results")
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    return _section(md, "fetch_pick_and_place")


def _section(md: str, name: str) -> str:
    return md.split("## " + EXPERIMENTS[name].title)[1].split("\n## ")[0]


def test_fetch_pick_and_place_rows_per_arm_verdicts_and_figure(tmp_path):
    """runs.csv keeps the run columns and adds the prior, its KL measure and the update
    schedule (defaulted for runs without them); one row per task and arm; each EASRL-SAC
    arm is compared with SAC+HER of its task; the goal is met only by the arm that clears
    all three parts."""
    jobs = [
        _pnp_job(space, prior, s, final)
        for space, prior, final in (
            ("latent", "none", 0.5),
            ("latent", "standard", 0.7),
            ("latent", "learned", 0.9),
            ("primitive", "none", 0.2),
        )
        for s in SEEDS
    ]
    jobs += [_pnp_job("latent", "learned", s, 0.6, env="FetchPush") for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.6, env="FetchPush") for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    folder = tmp_path / "results" / "fetch_pick_and_place"
    header = (folder / "runs.csv").read_text().splitlines()[0].split(",")
    for column in (
        *("env.name", "action_space.name", "algo.prior", "algo.kl_space", "algo.utd_basis"),
        *("algo.utd_ratio", "algo.actor_every", "algo.prior_init_steps", "algo.kl_in_target"),
        *("action_space.min_macro_length", "algo.demo_fraction", "total_env_steps", "seed"),
        *("algo.bc_weight", "status", "success_rate", "macro_length_mean"),
    ):
        assert column in header
    runs = read_csv(folder / "runs.csv")
    assert {r["algo.prior"] for r in runs} == {"none", "standard", "learned"}
    floors = {(r["action_space.name"], r["action_space.min_macro_length"]) for r in runs}
    assert floors == {("latent", "1"), ("primitive", "-")}  # SAC+HER executes no macros
    keys = ("algo.kl_space", "algo.utd_basis", "algo.utd_ratio", "algo.actor_every")
    keys += ("algo.prior_init_steps", "algo.demo_fraction", "algo.bc_weight")
    defaults = {tuple(r[k] for k in keys) for r in runs}
    assert defaults == {("box", "env_steps", "1.0", "1", "0", "0.0", "0.0")}  # configs lack these
    arm = "1 update per env step | 200000 | 3"
    assert f"| FetchPickAndPlace | EASRL-SAC | learned | {arm} | 0.90 ± 0.00 | 0.90 ± 0.00 |" in md
    assert f"| FetchPickAndPlace | EASRL-SAC | none | {arm} | 0.50 ± 0.00 |" in md
    assert f"| FetchPickAndPlace | SAC+HER | none | {arm} | 0.20 ± 0.00 |" in md
    assert f"| FetchPush | EASRL-SAC | learned | {arm} | 0.60 ± 0.00 |" in md
    assert md.count("| FetchPickAndPlace |") == 4 and md.count("| FetchPush |") == 2
    assert "| 3/3 | 200,000 |" in md  # the learned prior reached 0.8 at the last evaluation
    assert (
        "FetchPickAndPlace at 200,000 env steps: EASRL-SAC + learned prior final eval success "
        "0.90 ± 0.00 (n=3) is higher than SAC+HER 0.20 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert (
        "FetchPush at 200,000 env steps: EASRL-SAC + learned prior final eval success "
        "0.60 ± 0.00 (n=3) is not distinguishable from SAC+HER 0.60 ± 0.00 (n=3)"
    ) in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert (
        f"{goal}EASRL-SAC + learned prior: **met**: mean final eval "
        "success 0.90 ± 0.00 (n=3), >= 0.8: yes; above SAC+HER 0.20 ± 0.00 (n=3): yes; "
        "executed macro length"
    ) in md
    assert f"{goal}EASRL-SAC: **not met**: mean final eval" in md
    assert md.count("**met**") == 1 and md.count("**not met**") == 2
    assert "Goal on FetchPush" not in md
    assert (tmp_path / "docs" / "results_fetch_pick_and_place.png").stat().st_size > 1000


def test_fetch_pick_and_place_goal_not_met_names_each_part(tmp_path):
    """High success with short macros and no gap to SAC+HER misses the goal, and says which
    parts failed; another KL measure and update schedule make an arm of their own, compared
    with the one SAC+HER arm."""
    schedule = dict(utd_basis="decisions", utd_ratio=2.0, actor_every=2)
    jobs = [_pnp_job("latent", "learned", s, 0.85, macro=(2.0, 1.0)) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.85) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.3, kl_space="pre_tanh", **schedule) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    assert "**met**" not in md
    line = next(x for x in md.splitlines() if x.startswith("- Goal") and "(2 updates" not in x)
    assert "EASRL-SAC + learned prior: **not met**" in line
    assert ">= 0.8: yes; above SAC+HER 0.85 ± 0.00 (n=3): no (95% CIs overlap)" in line
    assert "env steps (training episodes, last 25%), >= 3: no." in line
    words = "2 updates per decision, actor every 2nd update"
    assert f"| EASRL-SAC | learned (pre-tanh KL) | {words} | 200000 | 3 | 0.30 ± 0.00 |" in md
    assert (
        f"EASRL-SAC + learned prior (pre-tanh KL) ({words}) final eval success 0.30 ± 0.00 "
        "(n=3) is lower than SAC+HER 0.85 ± 0.00 (n=3): **disagrees** with the paper."
    ) in md


def test_fetch_pick_and_place_policy_started_at_the_prior_is_an_arm_of_its_own(tmp_path):
    """Runs whose policy was first fitted to the prior are not pooled with those that were
    not: their own row (named in the prior column), verdict against SAC+HER and goal line."""
    jobs = [_pnp_job("latent", "learned", s, 0.5) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.9, prior_init_steps=1000) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    runs = read_csv(tmp_path / "results" / "fetch_pick_and_place" / "runs.csv")
    assert sorted(r["algo.prior_init_steps"] for r in runs) == ["0"] * 6 + ["1000"] * 3
    arm = "1 update per env step | 200000 | 3"
    started = "policy started at the prior (1,000 steps)"
    assert f"| EASRL-SAC | learned | {arm} | 0.50 ± 0.00 |" in md
    assert f"| EASRL-SAC | learned, {started} | {arm} | 0.90 ± 0.00 |" in md
    assert f"| SAC+HER | none | {arm} | 0.20 ± 0.00 |" in md
    assert md.count("| FetchPickAndPlace |") == 3
    rows = [x for x in md.splitlines() if x.startswith("| FetchPickAndPlace |")]
    assert started not in rows[0] and started in rows[1]  # the preset's start first
    at = "FetchPickAndPlace at 200,000 env steps: "
    assert (
        f"{at}EASRL-SAC + learned prior, {started} final eval success 0.90 ± 0.00 (n=3) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert f"{at}EASRL-SAC + learned prior final eval success 0.50 ± 0.00 (n=3)" in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert f"{goal}EASRL-SAC + learned prior, {started}: **met**:" in md
    assert f"{goal}EASRL-SAC + learned prior: **not met**:" in md


def test_fetch_pick_and_place_td_target_without_the_kl_is_an_arm_of_its_own(tmp_path):
    """Runs whose TD target bootstraps from min Q' alone (``algo.kl_in_target=false``) are
    an arm of their own: their row (named in the prior column), verdict and goal line; runs
    made before the key existed pool with those that set it true, SAC's target."""
    jobs = [_pnp_job("latent", "learned", s, 0.5) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s + 100, 0.5, kl_in_target=True) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.9, kl_in_target=False) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    runs = read_csv(tmp_path / "results" / "fetch_pick_and_place" / "runs.csv")
    assert [r["algo.kl_in_target"] for r in runs].count("False") == 3
    assert [r["algo.kl_in_target"] for r in runs].count("True") >= 3
    arm = "1 update per env step | 200000"
    without = "TD target without the KL"
    assert f"| EASRL-SAC | learned | {arm} | 6 | 0.50 ± 0.00 |" in md  # unset and true pooled
    assert f"| EASRL-SAC | learned, {without} | {arm} | 3 | 0.90 ± 0.00 |" in md
    assert f"| SAC+HER | none | {arm} | 3 | 0.20 ± 0.00 |" in md
    rows = [x for x in md.splitlines() if x.startswith("| FetchPickAndPlace |")]
    assert len(rows) == 3
    assert without not in rows[0] and without in rows[1]  # SAC's TD target first
    at = "FetchPickAndPlace at 200,000 env steps: "
    assert (
        f"{at}EASRL-SAC + learned prior, {without} final eval success 0.90 ± 0.00 (n=3) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert f"{at}EASRL-SAC + learned prior final eval success 0.50 ± 0.00 (n=6)" in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert f"{goal}EASRL-SAC + learned prior, {without}: **met**:" in md
    assert f"{goal}EASRL-SAC + learned prior: **not met**:" in md


def test_fetch_pick_and_place_sac_her_without_the_entropy_term_is_an_arm_of_its_own(tmp_path):
    """SAC+HER with ``algo.kl_in_target=false`` (no prior: the TD target without the entropy
    term) is a row of its own; an EASRL-SAC arm is compared with the SAC+HER of its own TD
    target, SAC's where that was not run."""
    jobs = [_pnp_job("latent", "learned", s, 0.5) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.9, kl_in_target=False) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.7, kl_in_target=False) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    arm = "1 update per env step | 200000 | 3"
    assert f"| SAC+HER | none, TD target without the entropy term | {arm} | 0.70 ± 0.00 |" in md
    at = "FetchPickAndPlace at 200,000 env steps: "
    assert (
        f"{at}EASRL-SAC + learned prior, TD target without the KL final eval success "
        "0.90 ± 0.00 (n=3) is higher than SAC+HER, TD target without the entropy term "
        "0.70 ± 0.00 (n=3)"
    ) in md
    assert (
        f"{at}EASRL-SAC + learned prior final eval success 0.50 ± 0.00 (n=3) is higher than "
        "SAC+HER 0.20 ± 0.00 (n=3)"
    ) in md


def test_fetch_pick_and_place_floored_macro_length_is_an_arm_of_its_own(tmp_path):
    """Runs whose executed macros were floored (``action_space.min_macro_length=3``) are an
    arm of their own: their row (named in the arm column), verdict and goal line; runs made
    before the key existed pool with those that set it to 1, and SAC+HER's runs (no macros)
    pool whether or not they record it. The floored arm is compared with the same SAC+HER
    as the unfloored one."""
    jobs = [_pnp_job("latent", "learned", s, 0.5) for s in SEEDS]
    jobs += [
        dict(_pnp_job("latent", "learned", s + 100, 0.5), action_space={"min_macro_length": 1})
        for s in SEEDS
    ]
    jobs += [
        dict(_pnp_job("latent", "learned", s, 0.9), action_space={"min_macro_length": 3})
        for s in SEEDS
    ]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    jobs += [
        dict(_pnp_job("primitive", "none", s + 100, 0.2), action_space={"min_macro_length": 1})
        for s in SEEDS
    ]
    md = _pnp_rendered(tmp_path, jobs)
    runs = read_csv(tmp_path / "results" / "fetch_pick_and_place" / "runs.csv")
    floors = [(r["action_space.name"], r["action_space.min_macro_length"]) for r in runs]
    assert (
        sorted(floors) == [("latent", "1")] * 6 + [("latent", "3")] * 3 + [("primitive", "-")] * 6
    )
    arm = "1 update per env step | 200000"
    floored = "macros >= 3 env steps"
    assert f"| EASRL-SAC | learned | {arm} | 6 | 0.50 ± 0.00 |" in md  # unset and 1 pooled
    assert f"| EASRL-SAC, {floored} | learned | {arm} | 3 | 0.90 ± 0.00 |" in md
    assert f"| SAC+HER | none | {arm} | 6 | 0.20 ± 0.00 |" in md
    rows = [x for x in md.splitlines() if x.startswith("| FetchPickAndPlace |")]
    assert len(rows) == 3
    assert floored not in rows[0] and floored in rows[1]  # the decoder's own length first
    assert "macros >= -" not in md and "SAC+HER, macros" not in md
    at = "FetchPickAndPlace at 200,000 env steps: "
    assert (
        f"{at}EASRL-SAC + learned prior, {floored} final eval success 0.90 ± 0.00 (n=3) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=6): **agrees** with the paper."
    ) in md
    assert (
        f"{at}EASRL-SAC + learned prior final eval success 0.50 ± 0.00 (n=6) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=6)"
    ) in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert f"{goal}EASRL-SAC + learned prior, {floored}: **met**:" in md
    assert f"{goal}EASRL-SAC + learned prior: **not met**:" in md
    assert md.count("**met**") == 1
    assert md.count("(floored at 3)") == 1  # the floored arm's macro verdict says why


def test_fetch_pick_and_place_floored_arm_meets_sac_her_of_its_td_target(tmp_path):
    """The floor on the macro length plays no part in choosing SAC+HER: a floored arm
    without the KL in its TD target meets the SAC+HER without the entropy term, as the
    unfloored one does."""
    no_kl = dict(kl_in_target=False)
    jobs = [_pnp_job("latent", "learned", s, 0.9, **no_kl) for s in SEEDS]
    jobs += [
        dict(_pnp_job("latent", "learned", s, 0.8, **no_kl), action_space={"min_macro_length": 3})
        for s in SEEDS
    ]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.7, **no_kl) for s in SEEDS]
    md = _pnp_rendered(tmp_path, jobs)
    at = "FetchPickAndPlace at 200,000 env steps: EASRL-SAC + learned prior, "
    sac_her = "SAC+HER, TD target without the entropy term 0.70 ± 0.00 (n=3)"
    assert (
        f"{at}TD target without the KL final eval success 0.90 ± 0.00 (n=3) is higher than "
        f"{sac_her}"
    ) in md
    assert (
        f"{at}TD target without the KL, macros >= 3 env steps final eval success "
        f"0.80 ± 0.00 (n=3) is higher than {sac_her}"
    ) in md
    assert md.count(" is higher than ") == 2


def test_fetch_pick_and_place_demo_replay_is_an_arm_of_its_own(tmp_path):
    """Runs that drew a share of each SAC batch from the demos (``algo.demo_fraction=0.5``)
    are an arm of their own beside the same arm without it (named in the arm column), for
    EASRL-SAC and SAC+HER alike; runs made before the key existed pool with those that set
    it to 0. Every EASRL-SAC arm, the demo-replay one too, meets SAC+HER without demo replay."""
    replay = dict(demo_fraction=0.5)
    jobs = [_pnp_job("latent", "learned", s, 0.5) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s + 100, 0.5, demo_fraction=0.0) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.9, **replay) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.7, **replay) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    runs = read_csv(tmp_path / "results" / "fetch_pick_and_place" / "runs.csv")
    shares = sorted((r["action_space.name"], r["algo.demo_fraction"]) for r in runs)
    assert shares == (
        [("latent", "0.0")] * 6
        + [("latent", "0.5")] * 3
        + [("primitive", "0.0")] * 3
        + [("primitive", "0.5")] * 3
    )
    arm = "1 update per env step | 200000"
    words = "demo replay (0.5 of each batch)"
    rows = [x for x in md.splitlines() if x.startswith("| FetchPickAndPlace |")]
    assert [row.split(" | ")[1:5] for row in rows] == [
        ["EASRL-SAC", "learned", "1 update per env step", "200000"],
        [f"EASRL-SAC, {words}", "learned", "1 update per env step", "200000"],
        ["SAC+HER", "none", "1 update per env step", "200000"],
        [f"SAC+HER, {words}", "none", "1 update per env step", "200000"],
    ]  # each arm without demo replay first, SAC+HER last
    assert f"| EASRL-SAC | learned | {arm} | 6 | 0.50 ± 0.00 |" in md  # unset and 0 pooled
    assert f"| EASRL-SAC, {words} | learned | {arm} | 3 | 0.90 ± 0.00 |" in md
    assert f"| SAC+HER | none | {arm} | 3 | 0.20 ± 0.00 |" in md
    assert f"| SAC+HER, {words} | none | {arm} | 3 | 0.70 ± 0.00 |" in md
    at = "FetchPickAndPlace at 200,000 env steps: "
    assert (
        f"{at}EASRL-SAC + learned prior, {words} final eval success 0.90 ± 0.00 (n=3) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert (
        f"{at}EASRL-SAC + learned prior final eval success 0.50 ± 0.00 (n=6) is "
        "higher than SAC+HER 0.20 ± 0.00 (n=3)"
    ) in md
    assert f"than SAC+HER, {words}" not in md and f"above SAC+HER, {words}" not in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert (
        f"{goal}EASRL-SAC + learned prior, {words}: **met**: mean final eval success "
        "0.90 ± 0.00 (n=3), >= 0.8: yes; above SAC+HER 0.20 ± 0.00 (n=3): yes;"
    ) in md
    assert f"{goal}EASRL-SAC + learned prior: **not met**:" in md
    assert md.count("**met**") == 1


def test_fetch_pick_and_place_behaviour_cloning_is_an_arm_of_its_own(tmp_path):
    """Demo replay with Q-filtered behaviour cloning (``algo.bc_weight``) is an arm of its own
    per weight, after demo replay alone, named in the arm column and the verdicts; runs made
    before the key existed pool with those that set it to 0."""
    replay = dict(demo_fraction=0.5)
    jobs = [_pnp_job("latent", "learned", s, 0.7, **replay) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s + 100, 0.7, **replay, bc_weight=0.0) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.85, **replay, bc_weight=1.0) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.8, **replay, bc_weight=0.1) for s in SEEDS]
    steps = dict(bc_weight=1.0, bc_target="steps")
    jobs += [_pnp_job("latent", "learned", s, 0.9, **replay, **steps) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    runs = read_csv(tmp_path / "results" / "fetch_pick_and_place" / "runs.csv")
    weights = sorted((r["algo.bc_weight"], r["algo.bc_target"]) for r in runs)
    assert weights == [("0.0", "window")] * 9 + [("0.1", "window")] * 3 + [
        ("1.0", "steps")] * 3 + [("1.0", "window")] * 3  # fmt: skip
    words = "demo replay (0.5 of each batch)"
    rows = [x for x in md.splitlines() if x.startswith("| FetchPickAndPlace |")]
    windows, steps = "Q-filtered BC on demo windows", "Q-filtered BC on the demo's steps"
    assert [row.split(" | ")[1] for row in rows] == [
        f"EASRL-SAC, {words}",
        f"EASRL-SAC, {words}, {windows} (weight 0.1)",
        f"EASRL-SAC, {words}, {steps} (weight 1)",
        f"EASRL-SAC, {words}, {windows} (weight 1)",
        "SAC+HER",
    ]
    arm = "learned | 1 update per env step | 200000"
    assert f"| EASRL-SAC, {words} | {arm} | 6 | 0.70 ± 0.00 |" in md  # unset and 0 pooled
    assert f"| EASRL-SAC, {words}, {windows} (weight 1) | {arm} | 3 | 0.85 ± 0.00 |" in md
    assert f"| EASRL-SAC, {words}, {steps} (weight 1) | {arm} | 3 | 0.90 ± 0.00 |" in md
    goal = "Goal on FetchPickAndPlace within 200,000 env steps, "
    assert (
        f"{goal}EASRL-SAC + learned prior, {words}, {windows} (weight 1): **met**: "
        "mean final eval success 0.85 ± 0.00 (n=3), >= 0.8: yes; above SAC+HER"
    ) in md


def test_fetch_pick_and_place_sac_her_with_demo_replay_is_the_baseline_only_where_alone(
    tmp_path,
):
    """SAC+HER without demo replay is the baseline wherever it was run, even where the
    demo-replay SAC+HER has the arm's TD target and it has not; SAC+HER with demo replay
    stands in only at a task where no SAC+HER without it was run, and is named as such."""
    replay, no_kl = dict(demo_fraction=0.5), dict(kl_in_target=False)
    jobs = [_pnp_job("latent", "learned", s, 0.9, **no_kl) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.2) for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.7, **replay, **no_kl) for s in SEEDS]
    jobs += [_pnp_job("latent", "learned", s, 0.6, env="FetchPush") for s in SEEDS]
    jobs += [_pnp_job("primitive", "none", s, 0.3, env="FetchPush", **replay) for s in SEEDS]
    md = _section(rendered(tmp_path, "fetch_pick_and_place", jobs), "fetch_pick_and_place")
    words = "demo replay (0.5 of each batch)"
    assert (
        "FetchPickAndPlace at 200,000 env steps: EASRL-SAC + learned prior, TD target without "
        "the KL final eval success 0.90 ± 0.00 (n=3) is higher than SAC+HER 0.20 ± 0.00 (n=3)"
    ) in md
    assert "above SAC+HER 0.20 ± 0.00 (n=3): yes" in md
    assert (
        "FetchPush at 200,000 env steps: EASRL-SAC + learned prior final eval success "
        f"0.60 ± 0.00 (n=3) is higher than SAC+HER, {words} 0.30 ± 0.00 (n=3)"
    ) in md
    assert md.count(" is higher than ") == 2


def test_fetch_pick_and_place_without_results_is_listed_as_not_run(tmp_path):
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    section = _section(md, "fetch_pick_and_place")
    assert "**Not run yet.**" in section
    assert "python scripts/train.py -m experiment=fetch_pick_and_place" in section
    assert not (tmp_path / "docs" / "results_fetch_pick_and_place.png").exists()
