"""Recorded macro-length probes (paper.probes.records) and their tables in docs/results.md."""

import json

import pytest
from config_helpers import sac_config
from fake_runs import SEEDS, write_sweep

from easrl.config import TrainConfig
from paper.probes.records import (
    PROBES_FILE,
    add_probe_entry,
    format_probes,
    load_probe_entries,
    probe_run_identity,
    record_probe,
)
from paper.report import collect, load_results, render

LATENT = {
    "states": 1024,
    "box": [-3.0, 3.0],
    "units": [
        {
            "unit": 21,
            "length_at": {"-3.0": 30.5, "0.0": 8.7, "3.0": 2.8},
            "policy_mean": 2.73,
            "policy_at_edge": 0.88,
        },
        {
            "unit": 20,
            "length_at": {"-3.0": 9.3, "0.0": 12.6, "3.0": 25.5},
            "policy_mean": 2.83,
            "policy_at_edge": 1.0,
        },
    ],
    "policy_at_edge_all_units": 0.33,
    "prior_at_edge_all_units": 0.02,
    "policy_length_mean": 2.1,
    "policy_length_le2": 0.68,
    "prior_length_mean": 13.2,
    "prior_length_le2": 0.0,
}


def _run(**kw):
    return probe_run_identity(TrainConfig(algo=sac_config(**kw), seed=101745), env_steps=6014)


def test_a_run_is_named_by_what_it_changed():
    assert _run()["setting"] == "preset"
    assert _run(clip_targets=True, q_init=-20.0)["setting"] == (
        "algo.clip_targets=True algo.q_init=-20.0"
    )
    cfg = TrainConfig(algo=sac_config(critic_input="latent"), her=False)
    assert probe_run_identity(cfg, 1500)["setting"] == "algo.critic_input=latent her=false"
    cfg = TrainConfig(decoder={"model": {"units": [12, 8, 4], "epochs": 1000}})
    run = probe_run_identity(cfg, 1500)
    assert (run["decoder_units"], run["decoder_epochs"]) == ([12, 8, 4], 1000)


def test_probing_a_run_again_replaces_its_row_and_keeps_the_others(tmp_path):
    path = tmp_path / PROBES_FILE
    add_probe_entry(path, "critic", _run(), {"q_by_length": {"1": 1.7}}, "cmd")
    add_probe_entry(path, "latent", _run(), LATENT, "cmd l")
    add_probe_entry(path, "critic", _run(q_init=-20.0), {"q_by_length": {"1": -4.5}}, "cmd")
    add_probe_entry(path, "critic", _run(), {"q_by_length": {"1": 1.6}}, "cmd")
    entries = load_probe_entries(path)
    assert [(e["probe"], e["run"]["setting"]) for e in entries] == [
        ("critic", "preset"),
        ("latent", "preset"),
        ("critic", "algo.q_init=-20.0"),
    ]
    assert entries[0]["result"]["q_by_length"] == {"1": 1.6} and entries[0]["commands"] == ["cmd"]


def test_recorded_commands_name_no_local_folder(tmp_path):
    path = tmp_path / PROBES_FILE
    cfg = TrainConfig(algo=sac_config(), seed=1)
    overrides = ["run='/tmp/my run'", "states=64", f"out={path}", "lengths=[1,3]", "json=true"]
    record_probe(path, "critic", cfg, 100, {"q_by_length": {"1": -1.0}}, overrides)
    record_probe(path, "critic", cfg, 100, {"q_by_length": {"1": -1.0}}, [f"out={path}"])
    commands = load_probe_entries(path)[0]["commands"]
    assert commands == [
        "python paper/scripts/critic_probe.py <run> states=64 'lengths=[1,3]' json=true",
        "python paper/scripts/critic_probe.py <run>",
    ]


def test_bad_records_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown probe"):
        add_probe_entry(tmp_path / PROBES_FILE, "actor", _run(), {}, "cmd")
    with pytest.raises(ValueError, match="missing"):
        add_probe_entry(tmp_path / PROBES_FILE, "critic", {"env": "FetchReach"}, {}, "cmd")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"probe": "critic"}))
    with pytest.raises(ValueError, match="not a probe record.*delete it"):
        load_probe_entries(bad)
    assert load_probe_entries(tmp_path / "absent.json") == []


def test_tables_show_every_probe_and_the_commands():
    entries = [
        {
            "probe": "critic",
            "run": _run(),
            "result": {"q_by_length": {"1": 1.724, "25": -1.716}},
            "commands": ["python paper/scripts/critic_probe.py <run>"],
        },
        {
            "probe": "latent",
            "run": _run(),
            "result": LATENT,
            "commands": ["python paper/scripts/latent_probe.py <run>"],
        },
    ]
    md = format_probes(entries)
    assert "| FetchReach | ? | 101745 | `preset` | 6,014 | +1.72 | -1.72 |" in md
    assert "21: 30.5 / 8.7 / 2.8: +2.73, 0.88; 20: 9.3 / 12.6 / 25.5: +2.83, 1.00" in md
    assert "| 0.33 (0.02) | 2.1 (0.68) | 13.2 |" in md
    assert (
        "Produced by `python paper/scripts/critic_probe.py <run>`; "
        "`python paper/scripts/latent_probe.py <run>`, on the checkpoint of "
        "`python scripts/train.py "
        "experiment=paper_fetch env=<task> action_space=latent seed=<seed>" in md
    )
    assert format_probes([]) == ""


def test_a_table_names_the_prior_and_floor_on_every_latent_row_once_one_row_does():
    def critic(run):
        return {"probe": "critic", "run": run, "result": {"q_by_length": {"1": -1.0}}}

    learned = TrainConfig(algo=sac_config(prior="learned", target_kl=10.0), seed=1)
    learned.action_space.min_macro_length = 3
    without = TrainConfig(algo=sac_config(demo_fraction=0.5), seed=1)
    primitive = TrainConfig(algo=sac_config(demo_fraction=0.5), seed=1)
    primitive.action_space.name = "primitive"
    runs = [probe_run_identity(c, 100) for c in (learned, without, primitive)]
    assert runs[1]["setting"] == "algo.demo_fraction=0.5"  # the record itself is unchanged
    md = format_probes([critic(r) for r in runs])
    assert "`algo.prior=learned algo.target_kl=10.0 action_space.min_macro_length=3`" in md
    assert "`algo.prior=none algo.demo_fraction=0.5 action_space.min_macro_length=1`" in md
    assert "| none (primitive actions) | 1 | `algo.demo_fraction=0.5` |" in md
    # a table where no row names them reads as before
    assert "| `preset` |" in format_probes([critic(probe_run_identity(TrainConfig(), 100))])


def test_report_renders_the_probes_under_their_experiment(tmp_path):
    job = dict(
        env="FetchPickAndPlace",
        algo="sac",
        space="latent",
        seed=SEEDS[0],
        total=6000,
        success=(0.0, 0.0),
    )
    sweep = write_sweep(tmp_path / "pnp", ["experiment=paper_fetch"], [job])
    collect("paper_fetch", [sweep], tmp_path / "results")
    path = tmp_path / "results" / "paper_fetch" / PROBES_FILE
    add_probe_entry(path, "latent", _run(), LATENT, "python paper/scripts/latent_probe.py <run>")
    assert load_results(tmp_path / "results")["paper_fetch"].probes[0]["result"] == LATENT
    md = render(tmp_path / "results", tmp_path / "docs").read_text()
    section = md[md.index("## 6. Fetch") :]
    assert "**Latent usage**" in section and "| 0.33 (0.02) |" in section
    collect("paper_fetch", [sweep], tmp_path / "results")  # a new collect keeps the record
    assert load_probe_entries(path)
