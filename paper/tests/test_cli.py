"""The paper scripts' Hydra command line (paper.cli, paper/conf/): bare words by position,
key=value overrides, --help, and one-line errors for bad input."""

from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
from fake_runs import SEEDS, write_sweep

from paper.cli import UsageError, check_overrides, to_overrides
from paper.report import collect, render

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = ROOT / "paper" / "scripts"


def script(name: str):
    """A paper script loaded as a module (its ``main(argv)`` runs it in this process)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(name: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPTS / f"{name}.py"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def test_bare_words_name_the_subjects_in_order():
    report = ("action", "experiment", "runs...")
    assert to_overrides(["render"], report) == ["action='render'"]
    assert to_overrides(["collect", "paper_beta", "m/a", "append=true"], report) == [
        "action='collect'",
        "experiment='paper_beta'",
        "runs=['m/a']",
        "append=true",
    ]
    assert to_overrides(["runs/it's here"], ("run",)) == ['run="runs/it\'s here"']
    with pytest.raises(UsageError, match=r"'b' is neither key=value .* \(run\)"):
        to_overrides(["a", "b"], ("run",))


def test_overrides_that_cannot_work_are_refused_before_hydra_runs():
    check_overrides("report", ["action=render", "hydra.run.dir=.", "+extra=1"])
    with pytest.raises(UsageError, match="unknown option 'rsults'; the options are action"):
        check_overrides("report", ["rsults=paper/results"])
    with pytest.raises(UsageError, match="several values: write a list, note=\\[a,b\\]"):
        check_overrides("report", ["note=a,b"])
    check_overrides("report", ["note=a,b"], multirun=True)  # a sweep is fine there
    with pytest.raises(UsageError, match="cannot read 'note=a;b'"):
        check_overrides("report", ["note=a;b"])


def test_collect_and_render_through_the_script(tmp_path, capsys):
    jobs = [dict(smdp=smdp, seed=s, success=(0.0, 0.5)) for smdp in (True, False) for s in SEEDS]
    sweep = write_sweep(tmp_path / "multirun" / "d", ["experiment=paper_smdp"], jobs)
    results, docs = tmp_path / "results", tmp_path / "docs"
    report = script("report")
    note = "note='2 cores, shared'"
    assert report.main(["collect", "paper_smdp", str(sweep), f"results={results}", note]) == 0
    assert "wrote" in capsys.readouterr().out
    meta = json.loads((results / "paper_smdp" / "meta.json").read_text())
    assert meta["note"] == "2 cores, shared" and meta["n_runs"] == 6
    assert report.main(["render", f"results={results}", f"docs={docs}"]) == 0
    page = (docs / "results.md").read_text()
    assert render(results, tmp_path / "library").read_text() == page  # as the library renders
    # key=value throughout, a where filter, appended runs refused a second time
    filtered = tmp_path / "filtered"
    args = [
        "action=collect",
        "experiment=paper_search",
        f"runs=[{sweep}]",
        "where={action_space.smdp: 'True'}",
        f"results={filtered}",
    ]
    assert report.main(args) == 0
    with open(filtered / "paper_search" / "runs.csv") as f:
        assert len(list(csv.DictReader(f))) == 3
    with pytest.raises(SystemExit, match="^error: .* already collected"):
        report.main([*args, "append=true"])


def test_bad_input_is_one_line_without_a_traceback(tmp_path):
    for args, says in (
        (["rendr"], "action=rendr: name the action, collect, render or migrate"),
        (["render", "docz=x"], "unknown option 'docz'"),
        (["collect", "paper_nope", "m/x"], "experiment=paper_nope: pick one of paper_search"),
        (["collect", "paper_smdp"], "collect needs the sweep folders"),
        (["collect", "paper_smdp", str(tmp_path / "gone")], "does not exist"),
    ):
        out = run("report", *args)
        assert out.returncode == 1, args
        assert out.stderr.startswith("error: ") and says in out.stderr, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and "Traceback" not in out.stderr


def test_every_script_explains_itself_with_help():
    for name, words in (
        ("report", ("collect", "render", "experiment:", "where:")),
        ("decoder_ceiling", ("decoder ceiling", "through:", "chunks:", "a bare word is")),
        ("critic_probe", ("macro critic", "lengths:", "out:")),
        ("latent_probe", ("latent units", "samples:", "values:")),
        ("failure_probe", ("fails", "episodes:", "left the goal")),
    ):
        out = run(name, "--help")
        assert out.returncode == 0, out.stderr
        assert f"== paper/scripts/{name}.py ==" in out.stdout
        assert all(word in out.stdout.lower() for word in words), (name, out.stdout)


def test_collect_by_the_library_matches_the_script(tmp_path):
    """The library's collect and the script's give the same result files."""
    jobs = [dict(beta=beta, seed=s) for beta in (0.1, 1.0) for s in SEEDS[:2]]
    sweep = write_sweep(tmp_path / "sweep", ["experiment=paper_beta"], jobs)
    by_library = collect("paper_beta", [sweep], tmp_path / "a", hardware="cpu")
    script("report").main(["collect", "paper_beta", str(sweep), f"results={tmp_path / 'b'}"])
    by_script = tmp_path / "b" / "paper_beta"
    for name in ("runs.csv", "curves.csv"):
        assert (by_library / name).read_text() == (by_script / name).read_text()
