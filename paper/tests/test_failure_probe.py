"""How a Fetch object task's episodes fail (paper.probes.failures, its script, its record)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from config_helpers import sac_config
from tensordict import TensorDict

from paper.probes.failures import OUTCOMES, episode_outcome, summarise
from paper.probes.records import format_probes, load_probe_entries

ROOT = Path(__file__).resolve().parents[2]
START = torch.tensor([1.3, 0.7, 0.42])  # a FetchPickAndPlace object's start on the table


def _episode(path, goal, lengths=None) -> TensorDict:
    """An episode whose object visits ``path`` (offsets from START, one per policy step)."""
    path = START + torch.tensor(path)
    n = path.shape[0]
    td = TensorDict(
        {
            "achieved_goal": torch.cat([START[None], path[:-1]]),
            "desired_goal": (START + torch.tensor(goal)).expand(n, 3),
            "next": {"achieved_goal": path},
        },
        [n],
    )
    if lengths is not None:
        td["next", "chunk_length"] = torch.tensor(lengths).reshape(n, 1)
    return td


@pytest.mark.parametrize(
    "path, goal, outcome",
    [
        ([[0.1, 0.0, 0.1], [0.2, 0.0, 0.2]], [0.21, 0.0, 0.2], "success"),
        ([[0.2, 0.0, 0.2], [0.4, 0.0, 0.0]], [0.21, 0.0, 0.2], "left_the_goal"),
        ([[0.0, 0.005, 0.0], [0.0, 0.0, 0.0]], [0.3, 0.0, 0.0], "untouched"),
        ([[0.0, 0.0, 0.05], [0.0, 0.0, 0.0]], [0.3, 0.0, 0.2], "lifted_elsewhere"),
        ([[0.05, 0.0, 0.0], [0.12, 0.0, 0.01]], [0.3, 0.0, 0.2], "pushed_not_lifted"),
    ],
)
def test_each_episode_gets_the_first_outcome_it_matches(path, goal, outcome):
    result = episode_outcome(_episode(path, goal))
    assert result["outcome"] == outcome
    assert result["goal_in_air"] == (goal[2] >= 0.02)
    final = (torch.tensor(path[-1]) - torch.tensor(goal)).norm()
    assert result["final_distance"] == pytest.approx(float(final))


def test_the_macro_length_is_the_mean_executed_length_and_one_for_primitive_actions():
    path, goal = [[0.1, 0.0, 0.0], [0.2, 0.0, 0.0]], [0.2, 0.0, 0.0]
    assert episode_outcome(_episode(path, goal, lengths=[3, 5]))["macro_length"] == 4.0
    assert episode_outcome(_episode(path, goal))["macro_length"] == 1.0


def test_the_summary_splits_the_shares_by_goal_height():
    up, low = [0.21, 0.0, 0.2], [0.21, 0.0, 0.0]
    outcomes = [
        episode_outcome(_episode([[0.2, 0.0, 0.2]], up, lengths=[4])),  # success, in the air
        episode_outcome(_episode([[0.0, 0.0, 0.0]], up, lengths=[2])),  # untouched, in the air
        episode_outcome(_episode([[0.2, 0.0, 0.0]], low, lengths=[6])),  # success, on the table
    ]
    summary = summarise(outcomes)
    assert summary["episodes"] == 3 and summary["goals_in_air"] == 2
    assert sum(summary["shares"].values()) == pytest.approx(1.0)
    assert summary["shares"]["success"] == pytest.approx(2 / 3)
    assert summary["success_goal_in_air"] == 0.5 and summary["success_goal_on_table"] == 1.0
    assert summary["per_outcome"]["success"] == {
        "episodes": 2,
        "macro_length": 5.0,
        "final_distance": pytest.approx(0.01),
    }
    assert summary["per_outcome"]["left_the_goal"]["episodes"] == 0
    json.dumps(summary)  # JSON-ready for the probe record
    with pytest.raises(ValueError, match="at least one"):
        summarise([])


def _script(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "paper" / "scripts" / "failure_probe.py"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )


def _fetch_run(tmp_path: Path, env: str, latent: bool = False) -> Path:
    """A real, tiny SAC+HER run on ``env``, trained and checkpointed: primitive actions, or
    (``latent``) 3-step raw chunks under the standard skill prior."""
    from easrl.config import ActionSpaceConfig, EnvConfig, LoggerConfig, TrainConfig
    from easrl.train.builders import make_run
    from easrl.train.loop import train

    cfg = TrainConfig(
        env=EnvConfig(name=env, max_episode_steps=10, position_control=True, demo_env=env),
        algo=sac_config(
            hidden=[16],
            init_random_frames=10,
            batch_size=16,
            buffer_size=500,
            prior="standard" if latent else "none",
        ),
        action_space=ActionSpaceConfig(
            name="raw_chunk", kind="raw_chunk", chunk_length=3, latent_low=-1.0, latent_high=1.0
        )
        if latent
        else ActionSpaceConfig(name="primitive", kind="primitive"),
        artifacts_dir=str(tmp_path / "artifacts"),
        logger=LoggerConfig(wandb=False),
        total_env_steps=30,
        eval_every=0,
        eval_episodes=1,
        checkpoint_every=30,
        progress=False,
        plot=False,
    )
    decoder = None
    if latent:
        from easrl.decoders.simple import RawChunkDecoder

        decoder = RawChunkDecoder(action_dim=4, chunk_length=3)
    folder = tmp_path / (env + ("-latent" if latent else ""))
    train(make_run(cfg, folder, decoder))
    return folder


@pytest.fixture(scope="module")
def push_run(tmp_path_factory) -> Path:
    """One tiny primitive FetchPush run for the tests of this module that only read it."""
    return _fetch_run(tmp_path_factory.mktemp("push"), "FetchPush")


def test_the_script_sorts_a_trained_runs_episodes_and_records_them(tmp_path, push_run):
    run = push_run
    record = tmp_path / "probes.json"
    out = _script(str(run), "episodes=3", "progress=false", "json=true", f"out={record}")
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["episodes"] == 3 and result["env_steps"] >= 30 and result["seed"] == 12345
    assert sum(result["shares"].values()) == pytest.approx(1.0)
    assert sum(p["episodes"] for p in result["per_outcome"].values()) == 3
    assert all(p["macro_length"] == 1.0 for p in result["per_outcome"].values() if p["episodes"])
    (entry,) = load_probe_entries(record)
    assert entry["probe"] == "failure" and entry["run"]["env"] == "FetchPush"
    assert entry["commands"] == [
        "python paper/scripts/failure_probe.py <run> episodes=3 progress=false json=true"
    ]
    md = format_probes([entry])
    assert md.startswith("**How the episodes fail**")
    assert "| FetchPush | none (primitive actions) |" in md and "| 3 |" in md
    assert "nan" not in md  # a class with no episodes reads "-"
    assert md.endswith("Produced by `python paper/scripts/failure_probe.py <run> episodes=3 "
                       "progress=false json=true`.")  # fmt: skip
    table = _script(str(run), "episodes=2", "progress=false")
    assert table.returncode == 0, table.stderr
    assert all(name in table.stdout for name in OUTCOMES) and "goal in the air" in table.stdout


def test_a_task_without_an_object_is_refused_in_one_line(tmp_path):
    run = _fetch_run(tmp_path, "FetchReach")
    out = _script(str(run), "episodes=2")
    assert out.returncode != 0 and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and out.stderr.startswith("error: ")
    assert "FetchReach" in out.stderr and "FetchPickAndPlace" in out.stderr
    missing = _script(str(tmp_path / "nope"))
    assert missing.returncode != 0 and "does not exist" in missing.stderr


def test_the_prior_mean_plays_through_the_decoder_and_gets_its_own_row(tmp_path, push_run):
    run = _fetch_run(tmp_path, "FetchPush", latent=True)
    record = tmp_path / "probes.json"
    for policy in ("actor", "prior_mean"):
        out = _script(str(run), "episodes=2", "progress=false", "json=true",
                      f"policy={policy}", f"out={record}")  # fmt: skip
        assert out.returncode == 0, out.stderr
        result = json.loads(out.stdout.strip().splitlines()[-1])
        assert result["policy"] == policy and result["episodes"] == 2
        used = [p["macro_length"] for p in result["per_outcome"].values() if p["episodes"]]
        # 3-step raw chunks in 10-step episodes: 3 + 3 + 3, then 1 step to the time limit
        assert used and all(length == 2.5 for length in used)
    actor, prior = load_probe_entries(record)
    assert prior["run"]["setting"] == actor["run"]["setting"] + "; policy: the skill prior's mean"
    out = _script(str(push_run), "episodes=1", "policy=prior_mean")
    assert out.returncode != 0 and "algo.prior.kind=none" in out.stderr.strip().splitlines()[-1]
    out = _script(str(push_run), "episodes=1", "policy=mean")
    assert out.returncode != 0 and "actor, prior_mean" in out.stderr.strip().splitlines()[-1]
