"""The profile benchmark times and profiles real SAC updates of a preset's run."""

from __future__ import annotations

from benchmarks import profile as bench


def test_an_arm_is_timed_on_a_filled_replay_and_profiled(tmp_path):
    out = bench.time_arm(
        [
            "experiment=paper_search_sac",
            "action_space=raw_chunk",  # a decoder built from the action space: nothing to fit
            "env.num_envs=2",
            "algo.batch_size=16",
            "algo.hidden=[8]",
            f"artifacts_dir={tmp_path}",
        ],
        transitions=32,
        updates=2,
        profiled=True,
    )
    assert out["replay"] >= 32 and out["batch_size"] == 16
    assert out["update_ms"] > 0 and out["sample_ms"] > 0
    assert out["macro_length"] == 4.0  # raw 4-step chunks
    assert out["own_pass_bc_ms"] is None  # no behaviour cloning in this preset
    names = {event.key for event in out["profile"]}
    assert "aten::addmm" in names  # the critics' and actor's layers ran under the profiler
