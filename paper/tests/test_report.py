"""Tests for paper.report: run folders -> result files -> tables (mean ± 95% t CI) -> markdown.

Fake sweeps are written in the exact layout of ``easrl.train.trainer`` (``metrics.json`` with
``history`` and ``config``, ``logs/<exp>/scalars/<group>/<name>.csv`` as torchrl's
CSVLogger writes them, ``.hydra/overrides.yaml``, the sweep's ``multirun.yaml``); one test
checks that layout against a real (tiny) training run.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import pytest
import yaml
from scipy import stats

from paper.report import (
    EXPERIMENTS,
    PAPER_SEEDS,
    _longest_budget_groups,
    collect,
    compare,
    early_late,
    find_runs,
    first_reach,
    format_ci,
    load_results,
    load_run,
    mean_ci,
    render,
)

SEEDS = PAPER_SEEDS[:3]


def write_run(
    run_dir: Path,
    *,
    env="ContinuousWorld-WallGap",
    algo="ppo",
    space="latent",
    seed=0,
    success=(0.0, 0.5),
    returns=(-500.0, -100.0),
    macro=(20.0, 10.0),
    smdp=True,
    sparse=False,
    beta=0.1,
    demo_env="ContinuousWorld-DownAndUp",
    total=300_000,
    status="ok",
    overrides=None,
    train_success=0.5,
    decoder_path=None,
    time_penalty=None,
    decoder_epochs=1000,
    decoder_units=(4, 2, 1),
    algo_extra=None,
) -> Path:
    """A run folder as scripts/train.py leaves it (two evaluations, a train curve)."""
    run_dir.mkdir(parents=True)
    steps = [total // 2, total]
    exp = f"{env}-{algo}-{space}-seed{seed}"
    hydra = run_dir / ".hydra"
    hydra.mkdir()
    config = {
        "env": {
            "name": env,
            "max_episode_steps": 400,
            "sparse": sparse,
            "goal_conditioned": False,
            "demo_env": demo_env,
            "num_envs": 8,
        },
        "algo": {"name": algo, "lr": 3e-4, **(algo_extra or {})},
        "action_space": {"name": space, "kind": space, "smdp": smdp, "reward_mode": "discounted"},
        "decoder": {
            "kind": "favae",
            "model": {"beta": beta, "epochs": decoder_epochs, "units": list(decoder_units)},
        },
        "seed": seed,
        "total_env_steps": total,
    }
    if time_penalty is not None:  # runs made before the key existed have none
        config["env"]["time_penalty"] = time_penalty
    (hydra / "config.yaml").write_text(yaml.safe_dump(config))
    (hydra / "overrides.yaml").write_text(
        yaml.safe_dump(overrides or [f"seed={seed}", f"algo={algo}", f"action_space={space}"])
    )
    if status != "ok":
        (run_dir / "metrics.json").write_text(
            json.dumps(
                {
                    "status": "error",
                    "error": "RuntimeError: boom",
                    "traceback": "...",
                    "total_wall_time_s": 1.0,
                    "run_dir": str(run_dir),
                }
            )
        )
        return run_dir
    history = [
        {
            "env_steps": s,
            "policy_steps": s // 10,
            "eval/success_rate": sr,
            "eval/return_mean": r,
            "eval/return_std": 1.0,
            "eval/macro_length_mean": 9.0,
            "eval/episode_env_steps_mean": 300.0,
            "eval/episodes": 20,
        }
        for s, sr, r in zip(steps, success, returns)
    ]
    metrics = {
        "status": "ok",
        "env": env,
        "algo": algo,
        "action_space": space,
        "seed": seed,
        "success_rate": success[-1],
        "return_mean": returns[-1],
        "macro_length_mean": 9.0,
        "env_steps": total + 7,
        "policy_steps": total // 10,
        "updates": 40,
        "resumed": 0,
        "train_wall_time_s": 12.5,
        "run_dir": str(run_dir),
        "checkpoint": "c.pt",
        "logs": str(run_dir / "logs"),
        "learning_curve": None,
        "decoder": {"path": decoder_path, "cached": True, "kind": "favae"} if decoder_path else {},
        "history": history,
        "total_wall_time_s": 20.0,
        "config": config,
    }
    (run_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    scalars = run_dir / "logs" / exp / "scalars"
    (scalars / "train").mkdir(parents=True)
    (scalars / "eval").mkdir(parents=True)
    n = 100  # one training row per collector batch, more than the binning keeps
    with open(scalars / "train" / "macro_length.csv", "w") as f:
        for i in range(n):
            f.write(f"{(i + 1) * total // n},{macro[0] + (macro[1] - macro[0]) * i / (n - 1)}\n")
    with open(scalars / "train" / "success_rate.csv", "w") as f:
        for i in range(n):
            f.write(f"{(i + 1) * total // n},{train_success}\n")
    with open(scalars / "eval" / "success_rate.csv", "w") as f:
        for s, sr in zip(steps, success):
            f.write(f"{s},{sr}\n")
    return run_dir


def write_sweep(root: Path, task: list[str], jobs: list[dict]) -> Path:
    root.mkdir(parents=True)
    (root / "multirun.yaml").write_text(
        yaml.safe_dump({"hydra": {"overrides": {"hydra": ["hydra.mode=MULTIRUN"], "task": task}}})
    )
    for i, job in enumerate(jobs):
        write_run(root / f"{i}-job", **job)
    return root


def rendered(tmp_path: Path, experiment: str, jobs: list[dict]) -> str:
    """docs/results.md after collecting ``jobs`` as one sweep of ``experiment``."""
    sweep = write_sweep(tmp_path / "sweep", [f"experiment={experiment}"], jobs)
    collect(experiment, [sweep], tmp_path / "results")
    return render(tmp_path / "results", tmp_path / "docs").read_text()


def rendered_after_appending(tmp_path: Path, experiment: str, sweep: str, jobs: list[dict]) -> str:
    """docs/results.md after appending ``jobs``, as the sweep folder ``sweep``, to the
    experiment's already collected runs (``rendered`` or ``collect`` first)."""
    folder = write_sweep(tmp_path / sweep, [f"experiment={experiment}"], jobs)
    collect(experiment, [folder], tmp_path / "results", append=True)
    return render(tmp_path / "results", tmp_path / "docs").read_text()


def test_mean_ci_matches_the_t_distribution():
    values = [0.2, 0.4, 0.9]
    ci = mean_ci(values)
    s = stats.tstd(values)
    assert ci.mean == pytest.approx(0.5)
    assert ci.n == 3
    assert ci.half_width == pytest.approx(stats.t.ppf(0.975, 2) * s / math.sqrt(3))
    assert ci.half_width == pytest.approx(4.302653 * s / math.sqrt(3), rel=1e-6)
    assert mean_ci(values, 0.9).half_width < ci.half_width
    assert math.isnan(mean_ci([1.0]).half_width) and mean_ci([]).n == 0
    assert mean_ci([1.0, float("nan"), 3.0]).n == 2
    assert format_ci(mean_ci([1.0])) == "1.00 (n=1)"
    assert format_ci(mean_ci([])) == "–"
    with pytest.raises(ValueError, match="confidence"):
        mean_ci(values, 1.5)


def test_compare_and_curve_helpers():
    assert compare([0.9, 1.0, 0.95], [0.0, 0.1, 0.05]) == "higher"
    assert compare([0.0, 0.1, 0.05], [0.9, 1.0, 0.95]) == "lower"
    assert compare([0.0, 1.0, 0.5], [0.4, 0.6, 0.5]) == "overlap"
    assert compare([1.0], [0.0]) == "overlap"  # no interval with one seed
    assert first_reach([(2000, 0.9), (1000, 0.5)], 0.8) == 2000.0
    assert first_reach([], 0.8) is None
    assert early_late([(0, 8.0), (50, 6.0), (100, 2.0)], 0.25) == (8.0, 2.0)
    assert all(math.isnan(v) for v in early_late([]))


def test_collect_and_render_search(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    task = [
        "experiment=paper_search",
        "algo=ppo",
        "action_space=latent,primitive",
        "seed=" + ",".join(map(str, SEEDS)),
        "total_env_steps=300000",
    ]
    latent = [0.6, 0.8, 1.0]
    primitive = [0.0, 0.05, 0.1]
    jobs = [
        dict(space="latent", seed=s, success=(0.1, sr), train_success=0.3 + 0.1 * i)
        for i, (s, sr) in enumerate(zip(SEEDS, latent))
    ]
    jobs += [
        dict(space="primitive", seed=s, success=(0.0, sr), train_success=0.0)
        for s, sr in zip(SEEDS, primitive)
    ]
    jobs.append(dict(space="primitive", seed=SEEDS[0], status="error"))
    sweep = write_sweep(tmp_path / "multirun" / "paper_search" / "d", task, jobs)
    assert len(find_runs([sweep])) == 7

    out = collect(
        "paper_search",
        [sweep],
        tmp_path / "results",
        note="reduced budget",
        hardware="TestCPU, 2 cores",
    )
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 7 and sum(r["status"] == "error" for r in rows) == 1
    assert {r["action_space.name"] for r in rows} == {"latent", "primitive"}
    with open(out / "curves.csv") as f:
        curves = list(csv.DictReader(f))
    train = [
        c
        for c in curves
        if c["run"] == "0" and c["source"] == "train" and c["metric"] == "macro_length"
    ]
    assert 0 < len(train) <= 40  # 100 logged rows, binned
    assert (
        sum(
            c["source"] == "eval" and c["metric"] == "success_rate" and c["run"] == "0"
            for c in curves
        )
        == 2
    )
    meta = json.loads((out / "meta.json").read_text())
    assert meta["commands"] == ["python scripts/train.py -m " + " ".join(task)]
    assert meta["seeds"] == sorted(SEEDS) and meta["total_env_steps"] == [300000]
    assert meta["n_runs"] == 7 and meta["n_failed"] == 1
    assert sum(p.stat().st_size for p in out.iterdir()) < 100_000

    md_path = render(tmp_path / "results", tmp_path / "docs")
    md = md_path.read_text()
    assert "python scripts/train.py -m experiment=paper_search algo=ppo" in md
    assert "seeds: 3 (the paper's" in md and "the paper used 10" in md
    assert "hardware: TestCPU, 2 cores" in md and "reduced budget" in md
    want = format_ci(mean_ci(latent))
    assert f"| ppo | latent | 300000 | 3 | {want} |" in md
    assert f"| ppo | primitive | 300000 | 3 | {format_ci(mean_ci(primitive))} |" in md
    assert "**agrees** with the paper" in md  # 0.8 ± 0.5 vs 0.05 ± 0.12: CIs apart
    # training-episode success, last 25% of env steps: 0.3, 0.4, 0.5 for latent
    late = format_ci(mean_ci([0.3, 0.4, 0.5]))
    assert (
        "At 300,000 env steps, EASRL-PPO training-episode success (last 25%) "
        f"{late} (n=3) is higher than ppo/primitive 0.00 ± 0.00"
    ) in md
    assert "Failed runs:" in md and "RuntimeError: boom" in md
    title = EXPERIMENTS["paper_search"].title
    assert f"| {title} | 6 | 3 | 300,000 | agrees: 2 |" in md  # the summary table
    for name in EXPERIMENTS:
        if name != "paper_search":
            section = md.split("## " + EXPERIMENTS[name].title)[1].split("\n## ")[0]
            assert "**Not run yet.**" in section
            assert f"python scripts/train.py -m experiment={name}" in section
    assert (tmp_path / "docs" / "results_paper_search.png").stat().st_size < 200_000
    readme = (tmp_path / "docs" / "results_readme_section.md").read_text()
    assert readme.startswith("## Results") and "docs/results_paper_search.png" in readme
    assert want in readme and "docs/results.md" in readme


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
    assert "| ppo | latent | 1000000 | 3 | 0.90 ± 0.00 |" in md
    assert "| ppo | latent | 300000 | 3 | 0.00 ± 0.00 |" in md
    assert (
        "At 1,000,000 env steps, EASRL-PPO final eval success 0.90 ± 0.00 (n=3) is higher "
        "than ppo/primitive 0.10 ± 0.00 (n=3): **agrees** with the paper."
    ) in md
    assert (
        "At 300,000 env steps, EASRL-PPO final eval success 0.00 ± 0.00 (n=3) is not "
        "distinguishable from ppo/primitive 0.00 ± 0.00 (n=3)"
    ) in md
    assert md.count("EASRL-PPO final eval success") == 2


def test_where_filter_reuses_another_sweep(tmp_path):
    jobs = [
        dict(smdp=smdp, seed=s, success=(0.0, 0.2 if smdp else 0.4))
        for smdp in (True, False)
        for s in SEEDS
    ]
    sweep = write_sweep(tmp_path / "smdp", ["experiment=paper_smdp"], jobs)
    out = collect(
        "paper_search", [sweep], tmp_path / "results", where={"action_space.smdp": "True"}
    )
    rs = load_results(tmp_path / "results")["paper_search"]
    assert len(rs.runs) == 3 and rs.meta["where"] == {"action_space.smdp": "True"}
    assert all(float(r["success_rate"]) == 0.2 for r in rs.runs)
    assert out.name == "paper_search"
    collect("paper_smdp", [sweep], tmp_path / "results")
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    assert (
        "| True | discounted | 300000 | 3 |" in md and "| False | discounted | 300000 | 3 |" in md
    )
    assert (
        "At 300,000 env steps, final eval success: SMDP on 0.20 ± 0.00 (n=3) is lower than "
        "SMDP off (bootstrap only) 0.40 ± 0.00 (n=3)"
    ) in md
    # runs at another budget are compared among themselves
    jobs = [
        dict(smdp=smdp, seed=s, total=1_000_000, success=(0.0, 0.5 if smdp else 0.1))
        for smdp in (True, False)
        for s in SEEDS
    ]
    md = rendered_after_appending(tmp_path, "paper_smdp", "smdp_1m", jobs)
    assert (
        "At 1,000,000 env steps, final eval success: SMDP on 0.50 ± 0.00 (n=3) is higher than "
        "SMDP off (bootstrap only) 0.10 ± 0.00 (n=3)"
    ) in md
    assert "At 300,000 env steps, final eval success: SMDP on 0.20 ± 0.00 (n=3) is lower" in md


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


def test_append_adds_runs_of_another_budget_and_tests_the_goal(tmp_path):
    short = write_sweep(
        tmp_path / "short",
        ["experiment=paper_fetch", "total_env_steps=30000"],
        [
            dict(
                env="FetchPickAndPlace",
                algo="sac",
                space=space,
                seed=s,
                total=30_000,
                success=(0.0, 0.1),
            )
            for space in ("latent", "primitive")
            for s in SEEDS[:2]
        ],
    )
    results = tmp_path / "results"
    collect("paper_fetch", [short], results, note="shared CPU")
    # a runs.csv from before the budget and the decoder epochs were group keys: the budget
    # is in total_env_steps_cfg, the epochs were 150 (GROUP_DEFAULTS)
    runs_csv = results / "paper_fetch" / "runs.csv"
    gone = ("total_env_steps", "decoder.model.epochs", "decoder.model.units")
    with open(runs_csv, newline="") as f:
        old_rows = list(csv.DictReader(f))
    with open(runs_csv, "w", newline="") as f:
        writer = csv.DictWriter(f, [k for k in old_rows[0] if k not in gone])
        writer.writeheader()
        writer.writerows([{k: v for k, v in r.items() if k not in gone} for r in old_rows])
    shutil.rmtree(short)  # the earlier run folders are gone (another session's /tmp)
    long = write_sweep(
        tmp_path / "long",
        ["experiment=paper_fetch"],
        [
            dict(
                env="FetchPickAndPlace",
                algo="sac",
                space="latent",
                seed=SEEDS[0],
                total=200_000,
                success=(0.85, 0.9),
            ),
            dict(
                env="FetchPickAndPlace",
                algo="sac",
                space="primitive",
                seed=SEEDS[0],
                total=200_000,
                success=(0.05, 0.1),
            ),
        ],
    )
    collect("paper_fetch", [long], results, append=True, note="one long seed.")
    rs = load_results(results)["paper_fetch"]
    assert sorted(int(r["run"]) for r in rs.runs) == list(range(6))
    assert {r["total_env_steps"] for r in rs.runs} == {"30000", "200000"}
    assert [r["decoder.model.epochs"] for r in rs.runs] == ["150", "150", "-", "-", "1000", "-"]
    assert rs.meta["total_env_steps"] == [30_000, 200_000] and rs.meta["n_runs"] == 6
    assert rs.meta["seeds"] == sorted(SEEDS[:2]) and len(rs.meta["sources"]) == 2
    assert len(rs.meta["commands"]) == 2 and rs.meta["note"] == "shared CPU. one long seed."
    assert {len(c) for c in rs.groups().values()} == {1, 2}  # budgets are separate rows
    run4 = [c for c in rs.curves if c["run"] == "4" and c["source"] == "eval"]
    assert run4 and {c["env_steps"] for c in run4} == {"100000", "200000"}
    md = render(results, tmp_path / "docs").read_text()
    assert "| FetchPickAndPlace | latent | 30000 | [4, 2, 1] | 150 | 2 | 0/2 |" in md
    assert "| FetchPickAndPlace | primitive | 30000 | - | - | 2 | 0/2 |" in md
    assert (
        "| FetchPickAndPlace | latent | 200000 | [4, 2, 1] | 1000 | 1 | 1/1 | 100000 (n=1) |" in md
    )
    assert (
        "FetchPickAndPlace at 200,000 env steps: EASRL-SAC (decoder [4, 2, 1] x 1000 "
        "epochs) final success"
    ) in md
    assert (
        "FetchPickAndPlace at 30,000 env steps: EASRL-SAC (decoder [4, 2, 1] x 150 "
        "epochs) final success 0.10 ± 0.00 (n=2) is not distinguishable from SAC+HER"
    ) in md
    assert (
        "Goal (EASRL-SAC reaches 0.8 eval success on FetchPickAndPlace within 200,000 "
        "env steps), decoder [4, 2, 1] x 1000 epochs: **met** in 1 of 1 runs."
    ) in md
    with pytest.raises(ValueError, match="already collected"):
        collect("paper_fetch", [long], results, append=True)
    assert len(load_results(results)["paper_fetch"].runs) == 6  # nothing lost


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


def test_decoder_ceiling_entries_are_rendered(tmp_path):
    sweep = write_sweep(
        tmp_path / "pnp",
        ["experiment=paper_fetch"],
        [
            dict(
                env="FetchPickAndPlace",
                algo="sac",
                space="latent",
                seed=SEEDS[0],
                total=200_000,
                success=(0.0, 0.0),
            )
        ],
    )
    collect("paper_fetch", [sweep], tmp_path / "results")
    row = dict(
        env="FetchPickAndPlace-v4",
        chunk="phase",
        through="fitted",
        episodes=20,
        success=0.05,
        ci_low=0.01,
        ci_high=0.24,
        macro_length=4.4,
        plan_length=4.1,
        mse=0.68,
    )
    entry = dict(
        decoder="favae-x.pt",
        units=[4, 2, 1],
        epochs=150,
        commands=["python s.py x"],
        hardware="2 cores",
        wall_time_s=120.0,
        rows=[row],
        action_range=dict(
            low=[-0.25, -0.5, -0.9, -1.0],
            high=[0.2, 0.6, 0.8, 1.0],
            length_low=4.0,
            length_high=34.0,
            length_mean=15.3,
            length_short=0.08,
        ),
    )
    (tmp_path / "results" / "paper_fetch" / "decoder_ceiling.json").write_text(json.dumps([entry]))
    assert load_results(tmp_path / "results")["paper_fetch"].ceiling == [entry]
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    assert "**Decoder ceiling** (no RL)" in md
    assert (
        (
            "Decoder `favae-x.pt` (latent units [4, 2, 1], 150 epochs); commandable actions "
            "per channel"
        )
        in md
        and "[-0.25, +0.20]" in md
        and "`python s.py x` (2 min" in md
    )
    assert "lengths 4-34, mean 15.3, 8% of latents decode to 1-2 steps. Produced by" in md
    assert "| FetchPickAndPlace | phase | fitted | 0.05 (0.01-0.24) | 4.4 | 0.6800 |" in md
    # the summary: one row per decoder, one column per measured (execution, plan end)
    assert (
        "| decoder (units x epochs) | x channel range | FetchPickAndPlace: fitted, plans "
        "end at phase |"
    ) in md
    assert "| [4, 2, 1] x 150 | -0.25..+0.20 | 0.05 |" in md


def test_errors_name_the_fix(tmp_path):
    with pytest.raises(ValueError, match="unknown experiment 'paper_nope'"):
        collect("paper_nope", [tmp_path], tmp_path / "r")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="sweep folder"):
        collect("paper_smdp", [tmp_path / "empty"], tmp_path / "r")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_runs([tmp_path / "missing"])
    with pytest.raises(FileNotFoundError, match="metrics.json"):
        load_run(tmp_path / "empty")
    md = render(tmp_path / "r", tmp_path / "docs").read_text()
    assert md.count("**Not run yet.**") == len(EXPERIMENTS)


def test_real_training_run_folder_is_read(tmp_path):
    """The fake layout above is what easrl.train.trainer really writes (a tiny real run)."""
    from easrl.config import ActionSpaceConfig, EnvConfig, LoggerConfig, PPOConfig, TrainConfig
    from easrl.train.run import run_from_config

    cfg = TrainConfig(
        env=EnvConfig(
            name="ContinuousWorld-DownOnly",
            max_episode_steps=50,
            sparse=False,
            goal_conditioned=False,
            demo_env="ContinuousWorld-DownOnly",
            num_envs=4,
        ),
        algo=PPOConfig(frames_per_batch=64, minibatch_size=32, epochs=1, hidden=[8]),
        action_space=ActionSpaceConfig(name="action_repeat", kind="action_repeat", max_repeat=4),
        logger=LoggerConfig(wandb=False),
        seed=SEEDS[0],
        total_env_steps=192,
        eval_every=64,
        eval_episodes=2,
        checkpoint_every=0,
        progress=False,
        plot=False,
        artifacts_dir=str(tmp_path / "artifacts"),
    )
    run_dir = tmp_path / "sweep" / "0-run"
    run_from_config(cfg, run_dir)
    run = load_run(run_dir)
    assert run.status == "ok" and run.seed == SEEDS[0]
    assert run.value("algo.name") == "ppo" and run.value("action_space.smdp") is True
    assert len(run.history) >= 2 and "eval/success_rate" in run.history[-1]
    assert "train/macro_length" in run.train_curves
    out = collect("paper_search", [tmp_path / "sweep"], tmp_path / "results")
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert rows[0]["algo.name"] == "ppo" and int(rows[0]["env_steps"]) >= 192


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


def test_plots_draw_each_setting_at_its_longest_budget_only():
    spec = EXPERIMENTS["paper_smdp"]  # group keys: (smdp, reward mode, budget)
    groups = {
        ("True", "discounted", "300000"): [{}],
        ("True", "discounted", "1000000"): [{}],
        ("False", "sum", "300000"): [{}],
    }
    kept = _longest_budget_groups(spec, groups)
    assert list(kept) == [("True", "discounted", "1000000"), ("False", "sum", "300000")]
    fetch = EXPERIMENTS["paper_fetch"]  # the budget sits inside the key: (task, space, budget, ...)
    reach = ("FetchReach", "latent", "4000", "[12, 8, 4]", "1000", "False", "default")
    short = ("FetchPickAndPlace", "latent", "30000", "[12, 8, 4]", "1000", "False", "default")
    full = ("FetchPickAndPlace", "latent", "200000", "[12, 8, 4]", "1000", "False", "default")
    kept = _longest_budget_groups(fetch, {reach: [{}], short: [{}], full: [{}]})
    assert list(kept) == [reach, full]


def test_summary_gives_seeds_per_setting(tmp_path):
    """Settings run with different seed counts show as a range in the summary."""
    jobs = [dict(space="latent", seed=s) for s in SEEDS]
    jobs += [dict(space="primitive", seed=s) for s in SEEDS[:2]]
    md = rendered(tmp_path, "paper_search", jobs)
    assert "| experiment | finished runs | seeds per setting |" in md
    assert f"| {EXPERIMENTS['paper_search'].title} | 5 | 2-3 |" in md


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


def test_the_committed_results_page_is_what_the_committed_results_render(tmp_path):
    """docs/results.md must be regenerated (paper/scripts/report.py render) whenever results/ or
    the report's code change."""
    root = Path(__file__).resolve().parents[2]
    page = render(root / "paper" / "results", tmp_path / "docs")
    for name in ("results.md", "results_readme_section.md"):
        committed = (root / "docs" / name).read_text()
        assert (tmp_path / "docs" / name).read_text() == committed, (
            f"docs/{name} is stale: run python paper/scripts/report.py render"
        )
    summary = page.read_text().split("## Summary", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in summary.splitlines() if line.startswith("| ")]
    readme = (root / "README.md").read_text()
    assert rows and all(row in readme for row in rows), "README's Results table is stale"


def test_reading_logs_does_not_import_torch():
    """The report reads run logs; importing it must stay light (no torch, no MuJoCo)."""
    import subprocess
    import sys

    code = "import sys, paper.report; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
