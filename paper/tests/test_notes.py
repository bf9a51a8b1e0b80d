"""The page's prose kept as data beside the results (paper.notes): read back as one line per
paragraph or list item, and shown where the page puts it."""

from __future__ import annotations

import json
from pathlib import Path

from fake_runs import SEEDS, write_sweep

from paper.notes import experiment_notes, gaps, read_prose
from paper.probes.ceiling_record import CEILING_INTRO
from paper.report import EXPERIMENTS, collect, render

ROOT = Path(__file__).resolve().parents[2]


def test_wrapped_lines_are_joined_and_items_kept_apart(tmp_path):
    path = tmp_path / "notes.md"
    path.write_text(
        "# a title for the reader\n\nFirst paragraph,\nwrapped.\n\nSecond one.\n"
        "- an item\n  going on - with a dash\n- another\n"
    )
    assert read_prose(path) == [
        "First paragraph, wrapped.",
        "Second one.",
        "- an item going on - with a dash",
        "- another",
    ]
    assert read_prose(tmp_path / "absent.md") == []


def test_notes_are_shown_where_the_page_puts_them(tmp_path):
    results = tmp_path / "results"
    (results / "paper_smdp").mkdir(parents=True)
    (results / "paper_smdp" / "setup.md").write_text("EASRL-PPO,\non WallGap.\n")
    (results / "paper_smdp" / "not_run_yet.md").write_text("Too slow\nhere.\n")
    (results / "gaps.md").write_text("- Budgets: reduced.\n- Seeds:\n  fewer.\n")
    page = render(results, tmp_path / "docs").read_text()
    section = page.split("## " + EXPERIMENTS["paper_smdp"].title)[1].split("\n## ")[0]
    assert "*Setup:* EASRL-PPO, on WallGap.\n" in section
    assert "*Why not yet:* Too slow here.\n" in section
    assert page.endswith(
        "## Where our setup differs from the paper's\n\n- Budgets: reduced.\n- Seeds: fewer.\n"
    )
    jobs = [dict(smdp=True, seed=s) for s in SEEDS]
    collect(
        "paper_smdp", [write_sweep(tmp_path / "sweep", ["experiment=paper_smdp"], jobs)], results
    )
    section = render(results, tmp_path / "docs").read_text().split("## 5.")[1]
    assert "*Setup:* EASRL-PPO, on WallGap." in section and "Why not yet" not in section


def test_without_notes_the_page_has_no_setup_and_no_gaps(tmp_path):
    page = render(tmp_path / "results", tmp_path / "docs").read_text()
    assert "*Setup:*" not in page and "Where our setup differs" not in page


def test_a_ceiling_record_has_the_intro_of_its_folder_or_the_default(tmp_path):
    results = tmp_path / "results"
    job = dict(env="FetchReach", algo="sac", space="latent", seed=SEEDS[0], total=4000)
    collect(
        "paper_fetch", [write_sweep(tmp_path / "s", ["experiment=paper_fetch"], [job])], results
    )
    row = dict(env="FetchReach-v4", chunk="5", through="raw", success=1.0, ci_low=0.8)
    entry = dict(
        decoder="d.pt",
        units=[4, 2, 1],
        epochs=150,
        commands=["c"],
        rows=[dict(row, ci_high=1.0, macro_length=5.0)],
        action_range=dict(low=[-1.0], high=[1.0], length_low=5, length_high=5),
    )
    (results / "paper_fetch" / "decoder_ceiling.json").write_text(json.dumps([entry]))
    assert CEILING_INTRO in render(results, tmp_path / "docs").read_text()
    (results / "paper_fetch" / "decoder_ceiling.md").write_text("**Decoder ceiling**:\nours.\n")
    page = render(results, tmp_path / "docs").read_text()
    assert "**Decoder ceiling**: ours.\n" in page and CEILING_INTRO not in page


def test_the_committed_notes_cover_every_experiment():
    results = ROOT / "paper" / "results"
    for name in EXPERIMENTS:
        assert experiment_notes(results, name).setup, f"paper/results/{name}/setup.md is missing"
    assert len(gaps(results)) >= 5
