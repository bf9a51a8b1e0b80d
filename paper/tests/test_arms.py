"""The ``arm`` column of experiment 9: what makes an arm, its backfill for rows
collected before it, and the write-up per task and arm with paired per-seed differences from
the primitive demos arm. Fake run folders only (no training)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import yaml
from fake_runs import SEEDS, write_sweep
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from paper.arms import arm_name, launch_words, legacy_arm, training_config
from paper.experiments.fetch_pick_and_place import (
    SPEC,
    Setting,
    demos_reference,
    equal_information,
)
from paper.plots import longest_budget_groups
from paper.report import EXPERIMENTS, collect, load_results, migrate, render
from paper.runs import load_result_set, load_run, migrate_results, read_csv, run_arm

ROOT = Path(__file__).resolve().parents[2]
NAME = "fetch_pick_and_place"
BOOKKEEPING = ["plot=false", "progress=false", "logger=csv", "checkpoint_every=100"]


def _job(preset, space, seed, final, *, env="FetchPickAndPlace", first=0.1, extra=(), **algo):
    """A run launched as ``experiment=<preset>`` (plus ``extra`` overrides and bookkeeping
    ones); ``algo`` adds SAC settings to its config."""
    return dict(
        env=env,
        algo="sac",
        space=space,
        seed=seed,
        total=200_000,
        success=(first, final),
        macro=(1.0, 1.0) if space == "primitive" else (4.0, 4.0),
        demo_env="FetchPickAndPlace",
        algo_extra={"prior": "none", **algo},
        overrides=[f"experiment={preset}", f"seed={seed}", *extra, *BOOKKEEPING],
    )


def _demos(seed, final, env="FetchPush", **kw):
    preset = "fetch_push_demos" if env == "FetchPush" else "fetch_pick_and_place_demos"
    return _job(preset, "primitive", seed, final, env=env, demo_fraction=0.5, bc_weight=1.0, **kw)


def _prior(seed, final, env="FetchPush", **kw):
    preset = "fetch_push_prior" if env == "FetchPush" else "fetch_pick_and_place_prior"
    algo = dict(prior="learned", demo_fraction=0.5, bc_weight=1.0, bc_target="steps")
    return _job(preset, "latent", seed, final, env=env, **{**algo, **kw})


def _her(seed, final, env="FetchPush", **kw):
    preset = "fetch_push_her" if env == "FetchPush" else "fetch_pick_and_place_her"
    return _job(preset, "primitive", seed, final, env=env, **kw)


def _edit(run: Path, config: dict | None = None, metrics: dict | None = None) -> None:
    """Change a fake run folder's config (``.hydra/config.yaml`` and ``metrics.json``'s) and
    final metrics, key by top-level key."""
    config_file, metrics_file = run / ".hydra" / "config.yaml", run / "metrics.json"
    cfg = yaml.safe_load(config_file.read_text())
    for key, value in (config or {}).items():
        if isinstance(value, dict) and isinstance(cfg.get(key), dict):
            cfg[key].update(value)
        else:
            cfg[key] = value
    config_file.write_text(yaml.safe_dump(cfg))
    data = json.loads(metrics_file.read_text())
    data["config"] = cfg
    data.update(metrics or {})
    metrics_file.write_text(json.dumps(data))


def _collected(tmp_path: Path, jobs: list[dict], edits=None) -> Path:
    sweep = write_sweep(tmp_path / "sweep", ["experiment=fetch_pick_and_place"], jobs)
    for i, edit in (edits or {}).items():
        _edit(sweep / f"{i}-job", **edit)
    return collect(NAME, [sweep], tmp_path / "results")


def _section(md: str) -> str:
    return md.split("## " + EXPERIMENTS[NAME].title)[1].split("\n## ")[0]


def _rendered(tmp_path: Path, docs: str = "docs") -> str:
    return _section(render(tmp_path / "results", tmp_path / docs).read_text())


def _strip_arms(runs_csv: Path) -> None:
    """``runs.csv`` as collected before the arm column existed."""
    with open(runs_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    header = [k for k in rows[0] if k != "arm"]
    with open(runs_csv, "w", newline="") as f:
        writer = csv.DictWriter(f, header, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)


def test_an_arm_is_the_preset_its_overrides_and_a_hash_of_the_training_config(tmp_path):
    """Runs of one preset share an arm whatever their seed and bookkeeping (where they write,
    how they are watched); the arm names the preset and the overrides that are not."""
    jobs = [_demos(s, 0.5) for s in SEEDS]
    edits = {
        i: {"config": {"progress": i == 0, "artifacts_dir": f"/a{i}", "logger": {"x": i}}}
        for i in range(3)
    }
    out = _collected(tmp_path, jobs, edits)
    rows = read_csv(out / "runs.csv")
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    assert header.index("arm") == header.index("total_env_steps") + 1
    arms = {r["arm"] for r in rows}
    assert len(arms) == 1
    (arm,) = arms
    preset, digest = arm.split(" #")
    assert preset == "fetch_push_demos" and len(digest) == 8
    assert launch_words(["experiment=x", "hydra/launcher=local_parallel", "++algo.lr=1"]) == (
        "x",
        ["algo.lr=1"],
    )


def test_runs_that_differ_in_any_training_key_are_arms_of_their_own(tmp_path):
    """A training key outside the group columns (``algo.lr``), or an override the command
    line adds, makes an arm of its own: its own row, named by its arm where the named
    settings alone would not tell the rows apart."""
    jobs = [_her(s, 0.2) for s in SEEDS]
    jobs += [_her(s, 0.6) for s in SEEDS]  # the same command line, another learning rate
    jobs += [_her(s, 0.4, extra=["eval_every=1000"]) for s in SEEDS]
    faster = {"config": {"algo": {"name": "sac", "lr": 1e-3, "prior": "none"}}}
    edits = {i: faster for i in (3, 4, 5)}
    out = _collected(tmp_path, jobs, edits)
    rows = read_csv(out / "runs.csv")
    arms = [r["arm"] for r in rows]
    assert len(set(arms[:3])) == len(set(arms[3:6])) == len(set(arms[6:])) == 1
    assert len(set(arms)) == 3
    assert arms[0].split(" #")[0] == arms[3].split(" #")[0] == "fetch_push_her"
    assert arms[6].split(" #")[0] == "fetch_push_her eval_every=1000"
    md = _rendered(tmp_path)
    table = md.split("**Per task and arm**")[0]
    sac_her = [x for x in table.splitlines() if x.startswith("| FetchPush | SAC+HER")]
    assert len(sac_her) == 3 and all(" [fetch_push_her" in x for x in sac_her)
    for arm in set(arms):
        assert f"| `{arm}` | SAC+HER | 3 |" in md


def test_the_hash_reads_the_composed_config_resolved(tmp_path):
    """``.hydra/config.yaml`` as Hydra writes it (interpolations unresolved) hashes as the
    resolved config does; bookkeeping interpolations do not matter."""
    jobs = [_her(SEEDS[0], 0.2), _her(SEEDS[1], 0.2)]
    sweep = write_sweep(tmp_path / "sweep", ["experiment=x"], jobs)
    for i, basis in enumerate(("${action_space.utd_basis}", "env_steps")):
        config_file = sweep / f"{i}-job" / ".hydra" / "config.yaml"
        cfg = yaml.safe_load(config_file.read_text())
        cfg["algo"]["schedule"] = {"utd_basis": basis}
        cfg["action_space"]["utd_basis"] = "env_steps"
        cfg["artifacts_dir"] = "${oc.env:EASRL_ARTIFACTS,artifacts}"
        config_file.write_text(yaml.safe_dump(cfg))
    a, b = load_run(sweep / "0-job"), load_run(sweep / "1-job")
    assert run_arm(a) == run_arm(b)
    assert a.composed["algo"]["schedule"]["utd_basis"] == "${action_space.utd_basis}"


def _composed(*overrides: str) -> dict:
    from easrl.config import register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    return OmegaConf.to_container(cfg, resolve=False)


def test_the_transfer_presets_arms_on_the_real_configs():
    """On the composed configs: ``fetch_push_demos`` and ``fetch_pick_and_place_demos
    env=FetchPush`` are one config (one hash) launched under two names (two arms); the
    pick-and-place task, another seed's bookkeeping and each transfer preset differ as they
    should."""
    push = _composed("experiment=fetch_push_demos", "seed=1")
    same = _composed("experiment=fetch_pick_and_place_demos", "env=FetchPush", "seed=2")
    home = _composed("experiment=fetch_pick_and_place_demos")
    watched = _composed("experiment=fetch_push_demos", "progress=true", "artifacts_dir=/x")
    a = arm_name(["experiment=fetch_push_demos", "seed=1"], push)
    b = arm_name(["experiment=fetch_pick_and_place_demos", "env=FetchPush", "seed=2"], same)
    c = arm_name(["experiment=fetch_pick_and_place_demos"], home)
    d = arm_name(["experiment=fetch_push_demos", "progress=true", "artifacts_dir=/x"], watched)
    assert a.split(" #")[1] == b.split(" #")[1] and a != b
    assert b.split(" #")[0] == "fetch_pick_and_place_demos env=FetchPush"
    assert c.split(" #")[1] != a.split(" #")[1]
    assert d == a
    hashes = {
        arm_name([f"experiment={p}"], _composed(f"experiment={p}")).split(" #")[1]
        for p in ("fetch_push_prior", "fetch_push_demos", "fetch_push_her")
    }
    assert len(hashes) == 3
    assert "seed" not in training_config(push) and "logger" not in training_config(push)


def test_rows_collected_before_the_arm_column_get_a_legacy_arm_of_their_recorded_settings(
    tmp_path,
):
    """Old rows (no ``arm``) are read with an arm backfilled from their group columns, so the
    tables pool exactly what they pooled before; ``migrate`` writes that arm down (once:
    again it changes nothing) and the page renders the same from either file. Appended
    runs get arms of their own, never pooled with old rows."""
    jobs = [_her(s, 0.2, env="FetchPickAndPlace") for s in SEEDS]
    jobs += [_her(s, 0.6, env="FetchPickAndPlace", demo_fraction=0.5) for s in SEEDS]
    jobs += [_prior(s, 0.9, env="FetchPickAndPlace") for s in SEEDS]
    out = _collected(tmp_path, jobs)
    new_md = _rendered(tmp_path, "docs_new")
    _strip_arms(out / "runs.csv")
    old_md = _rendered(tmp_path, "docs_old")
    assert old_md.split("**Per task and arm**")[0] == new_md.split("**Per task and arm**")[0]
    rs = load_result_set(out, SPEC.group_by)
    arms = [r["arm"] for r in rs.runs]
    assert all(a.startswith("legacy #") for a in arms)
    assert len(set(arms[:3])) == len(set(arms[3:6])) == len(set(arms[6:])) == 1
    assert len(set(arms)) == 3  # rows that differ in a recorded column stay apart
    path, filled = migrate(NAME, tmp_path / "results")
    assert filled == 9 and [r["arm"] for r in read_csv(path)] == arms
    before = path.read_text()
    assert migrate_results(out, SPEC.group_by) == 0 and path.read_text() == before
    assert _rendered(tmp_path, "docs_migrated") == old_md
    # runs appended to the old file: arms of their own beside the legacy ones
    _strip_arms(path)
    late = _her(782861, 0.3, env="FetchPickAndPlace")
    more = write_sweep(tmp_path / "more", ["experiment=x"], [late])
    collect(NAME, [more], tmp_path / "results", append=True)
    rows = read_csv(path)
    assert [r["arm"] for r in rows[:9]] == arms
    assert rows[9]["arm"].startswith("fetch_pick_and_place_her #")
    groups = load_results(tmp_path / "results")[NAME].groups()
    assert sorted(len(v) for v in groups.values()) == [1, 3, 3, 3]
    assert legacy_arm({"a": "1"}) != legacy_arm({"a": "1", "decoder_capacity": "x"})


def test_the_committed_rows_get_one_legacy_arm_per_recorded_setting():
    """The committed results' rows (their run folders gone) each have an arm (written down
    or backfilled), and rows share one exactly where they share every group column and
    decoder record."""
    rs = load_results(ROOT / "paper" / "results")[NAME]
    assert all(row["arm"] for row in rs.runs)
    keys = [k for k in SPEC.group_by if k != "arm"]
    by_setting: dict[tuple, set[str]] = {}
    for row in (r for r in rs.runs if r["arm"].startswith("legacy #")):
        setting = tuple(row[k] for k in keys) + (row["decoder_capacity"],)
        by_setting.setdefault(setting, set()).add(row["arm"])
    assert by_setting and all(len(arms) == 1 for arms in by_setting.values())
    assert len({a for arms in by_setting.values() for a in arms}) == len(by_setting)
    legacy = [k for k in rs.groups() if k[-1].startswith("legacy #")]
    assert len(legacy) == len({k[:-1] for k in legacy})  # no setting split into two arms


def test_the_write_up_pairs_each_arm_with_the_primitive_demos_arm_over_shared_seeds(tmp_path):
    """Per task and arm: final-policy success, median env steps to 0.8, mean eval success
    over the run, train wall time; then each arm minus the primitive demos arm per seed both
    ran (seeds it lacks are left out), and a verdict for each EASRL-SAC arm. A task without
    the primitive demos arm says so and gives its command."""
    jobs = [_demos(s, 0.5, first=0.5) for s in SEEDS[:2]]
    jobs += [_prior(s, 0.9, first=0.7) for s in SEEDS]
    jobs += [_her(s, 0.2, first=0.2) for s in SEEDS]
    jobs += [_her(s, 0.2, env="FetchPickAndPlace") for s in SEEDS]
    edits = {i: {"metrics": {"train_wall_time_s": 3600.0}} for i in (0, 1)}
    edits.update({i: {"metrics": {"train_wall_time_s": 7200.0}} for i in (2, 3, 4)})
    _collected(tmp_path, jobs, edits)
    md = _rendered(tmp_path)
    write_up = md.split("**Per task and arm**")[1]
    arms = {r["arm"] for r in read_csv(tmp_path / "results" / NAME / "runs.csv")}
    demos, her = (
        next(a for a in arms if a.startswith(p)) for p in ("fetch_push_d", "fetch_push_h")
    )
    assert "*FetchPush at 200,000 env steps:*" in write_up
    assert f"| `{demos}` | SAC+HER, demo replay (0.5 of each batch), Q-filtered BC" in write_up
    assert "| 2 | 0.50 ± 0.00 | never (0/2 reached) | 0.50 ± 0.00 | 1.00 ± 0.00 |" in write_up
    assert "| 3 | 0.90 ± 0.00 | 200,000 (3/3 reached) | 0.80 ± 0.00 | 2.00 ± 0.00 |" in write_up
    assert f"Paired with the primitive demos arm `{demos}` (2 seeds):" in write_up
    shared = ", ".join(str(s) for s in sorted(SEEDS[:2]))
    assert (
        f"| {shared} | +0.40 ± 0.00 (n=2) | – | +0.30 ± 0.00 (n=2) | +1.00 ± 0.00 (n=2) |"
    ) in write_up
    assert f"| `{her}` | SAC+HER | {shared} | -0.30 ± 0.00 (n=2) | – |" in write_up
    assert (
        "No primitive demos arm on FetchPickAndPlace at 200,000 env steps yet "
        "(`python scripts/train.py -m experiment=fetch_pick_and_place_demos`)"
    ) in write_up
    assert (
        "final-policy success minus that of the primitive demos arm (SAC+HER, demo replay (0.5 "
        "of each batch), Q-filtered BC on demo windows (weight 1)), paired over seeds "
        f"{shared}: +0.40 ± 0.00 (n=2): **agrees** with the paper."
    ) in md
    assert md.count("paired over seeds") == 1  # EASRL-SAC arms only


def test_the_write_up_renders_the_committed_results():
    """Today's runs have no primitive demos arm: the write-up lists each task's arms and
    gives the command that would add it."""
    rs = load_results(ROOT / "paper" / "results")[NAME]
    text = equal_information(SPEC, rs)
    for task, preset in (("FetchPickAndPlace", "pick_and_place"), ("FetchPush", "push")):
        assert f"*{task} at 200,000 env steps:*" in text
        assert (
            f"`python scripts/train.py -m experiment=fetch_{preset}_demos`" in text
            or f"Paired with the primitive demos arm `fetch_{preset}_demos" in text
        )
    legacy = [k for k in rs.groups() if k[-1].startswith("legacy #")]
    assert legacy and text.count("| `legacy #") >= len(legacy)


def _key(arm: str, *, env="FetchPush", budget="200000", demo="0.5", bc="1.0") -> Setting:
    return Setting(
        env, "primitive", "none", "box", "env_steps", "1.0", "1", "0", "True", "-", demo, bc,
        "window", budget, arm,
    )  # fmt: skip


def test_the_primitive_demos_arm_is_the_plain_preset_first_then_the_one_with_most_seeds():
    plain = _key("fetch_push_demos #01")
    renamed = _key("fetch_pick_and_place_demos env=FetchPush #01")
    tweaked = _key("fetch_push_demos algo.lr=0.01 #02")
    no_bc = _key("fetch_push_her algo.demos.fraction=0.5 #03", bc="0.0")
    no_replay = _key("x #04", demo="0.0")
    groups = {plain: [{}], renamed: [{}] * 2, tweaked: [{}] * 3, no_bc: [{}] * 4, no_replay: [{}]}
    assert demos_reference(groups, "FetchPush", "200000") == renamed  # a plain launch, 2 seeds
    del groups[renamed]
    assert demos_reference(groups, "FetchPush", "200000") == plain  # before more seeds
    del groups[plain]
    assert demos_reference(groups, "FetchPush", "200000") == tweaked  # SAC+HER + replay + BC
    del groups[tweaked]
    assert demos_reference(groups, "FetchPush", "200000") is None  # no BC, or no replay
    assert demos_reference({plain: [{}]}, "FetchPush", "30000") is None  # another budget


def test_plots_keep_every_arm_of_a_setting_at_its_longest_budget():
    short, full = _key("a #1", budget="30000"), _key("a #2", budget="200000")
    twin = _key("b #3", budget="200000")
    kept = longest_budget_groups(SPEC, {short: [{}], full: [{}], twin: [{}]})
    assert list(kept) == [full, twin]
