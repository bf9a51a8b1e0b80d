"""Tests for paper.report: run folders -> result files -> tables (mean ± 95% t CI) -> markdown.

The fake sweeps of :mod:`fake_runs` are written in the exact layout of ``easrl.train.trainer``;
one test checks that layout against a real (tiny) training run.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
from fake_runs import SEEDS, rendered, rendered_after_appending, write_run, write_sweep

from paper.plots import longest_budget_groups
from paper.report import EXPERIMENTS, collect, load_results, render
from paper.runs import find_runs, load_run
from paper.stats import format_ci, mean_ci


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
    # the keys whose preset default changed are pinned to what the runs ran with
    pins = "algo.gamma=0.99 algo.reward_scale=1.0 algo.prior.coef=0.01"
    assert meta["commands"] == ["python scripts/train.py -m " + " ".join(task) + " " + pins]
    assert meta["seeds"] == sorted(SEEDS) and meta["total_env_steps"] == [300000]
    assert meta["n_runs"] == 7 and meta["n_failed"] == 1
    assert sum(p.stat().st_size for p in out.iterdir()) < 100_000

    md_path = render(tmp_path / "results", tmp_path / "docs")
    md = md_path.read_text()
    assert "python scripts/train.py -m experiment=paper_search algo=ppo" in md
    assert "seeds: 3 (the paper's" in md and "the paper used 10" in md
    assert "hardware: TestCPU, 2 cores" in md and "reduced budget" in md
    want = format_ci(mean_ci(latent))
    assert f"| ppo | latent | 0.99 | 1.0 | none | - | 300000 | 3 | {want} |" in md
    cell = format_ci(mean_ci(primitive))
    assert f"| ppo | primitive | 0.99 | 1.0 | none | - | 300000 | 3 | {cell} |" in md
    assert "**agrees** with the paper" in md  # 0.8 ± 0.5 vs 0.05 ± 0.12: CIs apart
    # training-episode success, last 25% of env steps: 0.3, 0.4, 0.5 for latent
    late = format_ci(mean_ci([0.3, 0.4, 0.5]))
    assert (
        "At 300,000 env steps (gamma 0.99, reward scale 1.0), EASRL-PPO training-episode "
        f"success (last 25%) {late} (n=3) is higher than ppo/primitive 0.00 ± 0.00"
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
    shutil.rmtree(short)  # the earlier run folders are gone (made on another machine)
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


def test_plots_draw_each_setting_at_its_longest_budget_only():
    spec = EXPERIMENTS["paper_smdp"]  # group keys: (smdp, reward mode, budget)
    groups = {
        ("True", "discounted", "300000"): [{}],
        ("True", "discounted", "1000000"): [{}],
        ("False", "sum", "300000"): [{}],
    }
    kept = longest_budget_groups(spec, groups)
    assert list(kept) == [("True", "discounted", "1000000"), ("False", "sum", "300000")]
    fetch = EXPERIMENTS["paper_fetch"]  # the budget sits inside the key: (task, space, budget, ...)
    reach = ("FetchReach", "latent", "4000", "[12, 8, 4]", "1000", "False", "default")
    short = ("FetchPickAndPlace", "latent", "30000", "[12, 8, 4]", "1000", "False", "default")
    full = ("FetchPickAndPlace", "latent", "200000", "[12, 8, 4]", "1000", "False", "default")
    kept = longest_budget_groups(fetch, {reach: [{}], short: [{}], full: [{}]})
    assert list(kept) == [reach, full]


def test_summary_gives_seeds_per_setting(tmp_path):
    """Settings run with different seed counts show as a range in the summary."""
    jobs = [dict(space="latent", seed=s) for s in SEEDS]
    jobs += [dict(space="primitive", seed=s) for s in SEEDS[:2]]
    md = rendered(tmp_path, "paper_search", jobs)
    assert "| experiment | finished runs | seeds per setting |" in md
    assert f"| {EXPERIMENTS['paper_search'].title} | 5 | 2-3 |" in md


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


def test_recorded_commands_pin_the_keys_whose_preset_default_changed(tmp_path):
    """Experiment 9 pins demo replay, BC and the update ratio: a run that left them to the
    preset records its own values, so its command reproduces it after the preset's default
    changed (the Fetch preset now replays the demos, at 1 update per decision). A key the
    command sets is not repeated."""
    fetch = dict(env="FetchPickAndPlace", algo="sac", total=200_000, success=(0.2, 0.4))
    old = write_run(
        tmp_path / "runs" / "old",
        **fetch,
        seed=SEEDS[0],
        overrides=["experiment=fetch_pick_and_place_prior", f"seed={SEEDS[0]}"],
    )
    bc = write_run(
        tmp_path / "runs" / "bc",
        **fetch,
        seed=SEEDS[1],
        overrides=["experiment=fetch_pick_and_place_prior", "algo.bc_weight=1.0"],
        algo_extra={"demo_fraction": 0.5, "bc_weight": 1.0, "bc_target": "steps"},
    )
    out = collect("fetch_pick_and_place", [old, bc], tmp_path / "results")
    commands = json.loads((out / "meta.json").read_text())["commands"]
    assert sorted(commands) == [
        "python scripts/train.py experiment=fetch_pick_and_place_prior algo.demos.bc_weight=1.0 "
        "algo.demos.fraction=0.5 algo.demos.bc_target=steps algo.schedule.utd_ratio=1.0",
        "python scripts/train.py experiment=fetch_pick_and_place_prior "
        f"seed={SEEDS[0]} algo.demos.fraction=0.0 algo.demos.bc_weight=0.0 "
        "algo.demos.bc_target=window algo.schedule.utd_ratio=1.0",
    ]
    task = ["experiment=fetch_pick_and_place_prior", "seed=1,2", "algo.bc_weight=0"]
    jobs = [dict(**fetch, seed=s, algo_extra={"demo_fraction": 0.5}) for s in (1, 2)]
    sweep = write_sweep(tmp_path / "sweep", task, jobs)
    out = collect("fetch_pick_and_place", [sweep], tmp_path / "results2")
    assert json.loads((out / "meta.json").read_text())["commands"] == [
        "python scripts/train.py -m experiment=fetch_pick_and_place_prior seed=1,2 "
        "algo.demos.bc_weight=0 algo.demos.fraction=0.5 algo.demos.bc_target=window "
        "algo.schedule.utd_ratio=1.0"
    ]
