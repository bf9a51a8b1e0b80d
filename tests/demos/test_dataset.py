"""Demo datasets: collection (single, batched), save/load round trip, loaders, bad files."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

import easrl
from easrl.demos.dataset import (
    FORMAT,
    DemoDataset,
    check_action_bounds,
    collect_demos,
    load_action_episodes,
)
from easrl.envs import make_env, make_expert
from easrl.envs.fetch import make_fetch_env
from easrl.envs.fetch_experts import make_fetch_expert
from easrl.errors import DatasetError


@pytest.fixture(scope="module")
def reach_demos() -> DemoDataset:
    env = make_fetch_env("FetchReach-v4", max_episode_steps=12)
    demos = collect_demos(env, make_fetch_expert("FetchReach-v4"), 3, seed=11, progress=False)
    env.close()
    return demos


def test_collect_single_env(reach_demos):
    td = reach_demos.td
    assert td.batch_size == (36,)
    assert td["episode"].tolist() == [0] * 12 + [1] * 12 + [2] * 12
    assert td["step"].tolist() == list(range(12)) * 3
    assert td["action"].shape == (36, 4) and td["expert_phase"].dtype == torch.int64
    assert td["next", "reward"].shape == (36, 1)
    # each episode ends with its (only) done flag
    done = td["next", "done"].squeeze(-1)
    assert done.nonzero().flatten().tolist() == [11, 23, 35]
    # consecutive steps chain: next observation of t == observation of t + 1
    torch.testing.assert_close(td["next", "observation"][:11], td["observation"][1:12])
    meta = reach_demos.meta
    assert meta["env"] == "FetchReach-v4" and meta["seed"] == 11
    assert meta["n_episodes"] == 3 and meta["success_rate"] == 1.0
    assert meta["expert"] == "FetchReachExpert"
    assert meta["action_spec"] == {
        "shape": [4],
        "dtype": "float32",
        "low": [-1.0] * 4,
        "high": [1.0] * 4,
    }
    assert meta["easrl_version"] == easrl.__version__ and "created" in meta
    assert [e.shape for e in reach_demos.action_episodes()] == [torch.Size([12, 4])] * 3
    assert len(reach_demos.phase_episodes()) == 3


def test_collect_is_seeded():
    def run():
        env = make_fetch_env("FetchPush-v4", max_episode_steps=5)
        return collect_demos(env, make_fetch_expert("FetchPush"), 2, seed=3, progress=False)

    torch.testing.assert_close(run().td["observation"], run().td["observation"])


def test_collect_batched_continuous_world_keeps_first_started_episodes():
    env = make_env("ContinuousWorld-DownOnly", num_envs=4, seed=0)
    expert = make_expert("ContinuousWorld-DownOnly", env=env)
    demos = collect_demos(env, expert, 6, seed=0, progress=False, env_name="CW-DownOnly")
    td = demos.td
    assert len(demos) == 6 and demos.meta["n_episodes"] == 6
    assert torch.equal(td["episode"].unique_consecutive(), torch.arange(6))
    for ep in demos.episodes():
        assert ep["step"].tolist() == list(range(ep.shape[0]))
        done = ep["next", "done"].squeeze(-1)
        assert bool(done[-1]) and not bool(done[:-1].any())
    assert demos.meta["success_rate"] == 1.0  # the expert reaches every goal (terminated)
    assert demos.meta["env"] == "CW-DownOnly"


def test_collect_batched_fetch_serial_env():
    env = make_fetch_env("FetchPickAndPlace-v4", num_envs=2, max_episode_steps=50)
    expert = make_fetch_expert("FetchPickAndPlace-v4", env=env)
    demos = collect_demos(env, expert, 3, seed=1, progress=False)
    env.close()
    assert demos.episode_lengths == [50, 50, 50]
    assert demos.meta["env"] == "FetchPickAndPlace-v4"
    assert demos.meta["action_spec"]["shape"] == [4]
    assert demos.meta["success_rate"] == 1.0


def test_save_load_round_trip(reach_demos, tmp_path):
    path = reach_demos.save(tmp_path / "reach")
    assert (path / "meta.json").is_file() and (path / "td").is_dir()
    back = DemoDataset.load(path)
    assert (back.td == reach_demos.td).all()
    assert back.meta == {"format": FORMAT, **json.loads(json.dumps(reach_demos.meta))}
    for a, b in zip(back.action_episodes(), reach_demos.action_episodes()):
        torch.testing.assert_close(a, b)
    assert [p.tolist() for p in back.phase_episodes()] == [
        p.tolist() for p in reach_demos.phase_episodes()
    ]
    eps = load_action_episodes(path, min_length=4)
    assert len(eps) == 3 and eps[0].dtype == torch.float32


def test_save_never_clobbers(reach_demos, tmp_path, monkeypatch):
    path = reach_demos.save(tmp_path / "ds")
    with pytest.raises(DatasetError, match="already exists"):
        reach_demos.save(path)
    # a save that dies half-way leaves the old dataset intact and no temp folders
    small = DemoDataset(reach_demos.td[:12].clone(), {"env": "other"})

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(json, "dump", boom)
    with pytest.raises(OSError, match="disk full"):
        small.save(path, overwrite=True)
    monkeypatch.undo()
    assert DemoDataset.load(path).td.shape == (36,)
    assert sorted(os.listdir(tmp_path)) == ["ds"]
    # overwrite=True replaces it atomically
    small.save(path, overwrite=True)
    assert DemoDataset.load(path).meta["env"] == "other"
    assert sorted(os.listdir(tmp_path)) == ["ds"]


def test_save_removes_a_killed_save_s_temp_folder(reach_demos, tmp_path):
    import socket
    import subprocess
    import sys

    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    ).stdout.strip()
    host = socket.gethostname().replace(".", "_")
    left = tmp_path / f".ds.{host}.{dead}.abcd1234.tmp"
    (left / "td").mkdir(parents=True)
    reach_demos.save(tmp_path / "ds")
    assert sorted(os.listdir(tmp_path)) == ["ds"]


def test_progress_bar_is_quiet_in_a_log(capsys):
    import time

    env = make_env("ContinuousWorld-DownOnly", num_envs=1)
    scripted = make_expert("ContinuousWorld-DownOnly", env=env)

    def expert(td):  # slow enough that every episode ends > 0.1 s after the previous one
        time.sleep(0.004)
        return scripted(td)

    collect_demos(env, expert, 12, seed=0, progress=True)
    err = capsys.readouterr().err
    updates = [u for u in err.replace("\r", "\n").splitlines() if "demos" in u]
    assert 1 <= len(updates) <= 3, updates  # the start and the end, not one per episode
    assert "12/12" in updates[-1]


def test_actions_outside_the_bounds_warn_or_refuse():
    inside = [torch.rand(10, 2) * 2 - 1]
    assert check_action_bounds(inside, -1.0, 1.0, "demos") == 0.0
    few = [torch.cat([torch.zeros(9, 2), torch.full((1, 2), 1.5)])]
    with pytest.warns(UserWarning, match=r"demos: 10\.0% of the demo action entries .* \[-1, 1\]"):
        assert check_action_bounds(few, -1.0, 1.0, "demos") == pytest.approx(0.1)
    units = torch.zeros(10, 2)
    units[:8] = 5.0 * torch.tensor([1.0, -1.0])  # 80% of the entries at +-5
    with pytest.raises(DatasetError, match=r"80\.0% .* other units .* rescale"):
        check_action_bounds([units], -1.0, 1.0, "my_demos.npz")


def test_load_rejects_non_dataset_folders(tmp_path):
    with pytest.raises(DatasetError, match="no such dataset folder"):
        DemoDataset.load(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="meta.json"):
        DemoDataset.load(tmp_path / "empty")


# ----------------------------------------------------------------------------- loaders
EPISODES = [np.random.default_rng(i).uniform(-1, 1, (t, 3)) for i, t in enumerate((6, 9, 5))]


def _check(eps):
    assert [tuple(e.shape) for e in eps] == [(6, 3), (9, 3), (5, 3)]
    for got, want in zip(eps, EPISODES):
        assert got.dtype == torch.float32
        np.testing.assert_allclose(got.numpy(), want, rtol=1e-6)


def _flat():
    action = torch.as_tensor(np.concatenate(EPISODES))
    episode = torch.repeat_interleave(torch.arange(3), torch.tensor([6, 9, 5]))
    return action, episode


def test_load_npz_per_episode_and_flat(tmp_path):
    np.savez(tmp_path / "a.npz", *EPISODES)
    _check(load_action_episodes(tmp_path / "a.npz"))
    # natural order of the names: ep_2 before ep_10
    many = {f"ep_{i}": np.full((4, 2), i, dtype=np.float32) for i in range(12)}
    np.savez(tmp_path / "many.npz", **many)
    assert [int(e[0, 0]) for e in load_action_episodes(tmp_path / "many.npz")] == list(range(12))
    action, episode = _flat()
    np.savez(tmp_path / "flat.npz", action=action.numpy(), episode=episode.numpy())
    _check(load_action_episodes(tmp_path / "flat.npz"))


def test_load_pt_variants(tmp_path):
    action, episode = _flat()
    variants = {
        "dict.pt": {"action": action, "episode": episode},
        "list.pt": [torch.as_tensor(e) for e in EPISODES],
        "episodes.pt": {"episodes": [torch.as_tensor(e) for e in EPISODES]},
    }
    for name, obj in variants.items():
        torch.save(obj, tmp_path / name)
        _check(load_action_episodes(tmp_path / name))
    torch.save(torch.zeros(4, 7, 2), tmp_path / "stacked.pt")
    assert [tuple(e.shape) for e in load_action_episodes(tmp_path / "stacked.pt")] == [(7, 2)] * 4


def test_load_tensordict_memmap_folder(tmp_path):
    action, episode = _flat()
    TensorDict({"action": action, "episode": episode}, [20]).memmap(tmp_path / "td")
    _check(load_action_episodes(tmp_path / "td"))


def _raises(path, *fragments, **kwargs):
    with pytest.raises(DatasetError) as info:
        load_action_episodes(path, **kwargs)
    msg = str(info.value)
    assert str(Path(path)) in msg, msg
    for frag in fragments:
        assert frag in msg, msg
    return msg


def test_bad_files_name_file_episode_and_fix(tmp_path):
    _raises(tmp_path / "nope.npz", "no such file", "collect_demos")
    (tmp_path / "x.csv").write_text("1,2\n")
    _raises(tmp_path / "x.csv", "unsupported file type")

    np.savez(tmp_path / "rank.npz", np.zeros((5, 2)), np.zeros(5))
    _raises(tmp_path / "rank.npz", "episode 1", "rank 1", "[T, A]")

    np.savez(tmp_path / "width.npz", np.zeros((5, 2)), np.zeros((5, 3)))
    _raises(tmp_path / "width.npz", "episode 1", "3 action channels", "same action space")
    _raises(tmp_path / "width.npz", "episode 0", "action_dim", action_dim=4)

    bad = np.zeros((6, 2))
    bad[3, 1] = np.nan
    np.savez(tmp_path / "nan.npz", np.zeros((5, 2)), np.zeros((5, 2)), bad)
    _raises(tmp_path / "nan.npz", "episode 2", "NaN/inf", "steps [3]", "drop")
    inf = np.zeros((6, 2))
    inf[0, 0] = np.inf
    np.savez(tmp_path / "inf.npz", inf)
    _raises(tmp_path / "inf.npz", "episode 0", "NaN/inf")

    np.savez(tmp_path / "none.npz")
    _raises(tmp_path / "none.npz", "no episodes")
    np.savez(tmp_path / "empty.npz", np.zeros((5, 2)), np.zeros((0, 2)))
    _raises(tmp_path / "empty.npz", "episode 1", "empty")

    np.savez(tmp_path / "short.npz", np.zeros((8, 2)), np.zeros((3, 2)))
    _raises(tmp_path / "short.npz", "episode 1", "3 steps", "min_length=4", "window", min_length=4)

    torch.save({"actions": torch.zeros(4, 2)}, tmp_path / "keys.pt")
    _raises(tmp_path / "keys.pt", "missing key(s) ['action', 'episode']")
    torch.save({"action": torch.zeros(4, 2), "episode": torch.zeros(3)}, tmp_path / "ep.pt")
    _raises(tmp_path / "ep.pt", "'episode' must be [T_total]")
    torch.save({"action": torch.zeros(4), "episode": torch.zeros(4)}, tmp_path / "a1.pt")
    _raises(tmp_path / "a1.pt", "rank 2")
    torch.save([torch.zeros(4, 2), "text"], tmp_path / "str.pt")
    _raises(tmp_path / "str.pt", "episode 1", "not a tensor")
    torch.save(torch.zeros(5), tmp_path / "vec.pt")
    _raises(tmp_path / "vec.pt", "[E, T, A]")
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    _raises(tmp_path / "junk.pt", "weights_only=True")
    (tmp_path / "folder").mkdir()
    _raises(tmp_path / "folder", "neither an easrl demo folder")


class _Evil:
    def __reduce__(self):  # would run code when unpickled without weights_only
        return (os.system, ("echo pwned",))


def test_untrusted_pickle_is_refused(tmp_path):
    torch.save({"action": _Evil()}, tmp_path / "evil.pt")
    _raises(tmp_path / "evil.pt", "weights_only=True", "only tensors")


# ----------------------------------------------------------------------------- script
SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "collect_demos.py"


@pytest.mark.parametrize(
    "overrides, env_name, n",
    [
        (["env=FetchReach", "n_episodes=2", "noise=0.05"], "FetchReach", 2),
        (["env=ContinuousWorld-DownOnly", "n_episodes=5"], "ContinuousWorld-DownOnly", 5),
    ],
)
def test_collect_demos_script(tmp_path, overrides, env_name, n):
    import subprocess
    import sys

    out = tmp_path / "demos"
    cmd = [sys.executable, str(SCRIPT), *overrides, f"out={out}", "progress=false"]
    cmd.append(f"hydra.run.dir={tmp_path / 'hydra'}")
    root = str(SCRIPT.parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    kw = {"capture_output": True, "text": True, "timeout": 180, "cwd": tmp_path, "env": env}
    run = subprocess.run(cmd, **kw)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "success rate" in run.stdout and str(out) in run.stdout
    ds = DemoDataset.load(out)
    assert ds.meta["env"] == env_name and ds.meta["n_episodes"] == n
    assert ds.meta["seed"] == 190312 and ds.meta["success_rate"] >= 0.5
    if env_name.startswith("Fetch"):
        return
    # a second run refuses to overwrite, before collecting anything
    again = subprocess.run(cmd, **kw)
    assert again.returncode != 0 and "already exists" in again.stderr


def test_full_disk_during_save_gives_one_line(tmp_path):
    import subprocess
    import sys

    script = (
        "import resource, signal, sys, torch\n"
        "from tensordict import TensorDict\n"
        "from easrl.demos.dataset import DemoDataset\n"
        "td = TensorDict({'action': torch.zeros(100000, 4),\n"
        "                 'episode': torch.zeros(100000, dtype=torch.long)}, [100000])\n"
        "signal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
        "resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))\n"
        "DemoDataset(td, {'env': 'x'}).save(sys.argv[1])\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "ds")], capture_output=True, text=True
    )
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("easrl.errors.DatasetError: could not write") and "disk is full" in last
    assert list(tmp_path.iterdir()) == [], "no temp folder left behind"
