"""Profile one SAC gradient update of a preset: where its milliseconds go (torch.profiler).

Builds the preset's run as ``scripts/train.py`` would (decoder, prior, demo replay, BC),
fills the replay buffer with ``profile.replay`` transitions of random latents (real
collection through the transform, relabelled as in training), then times
``profile.updates`` updates (each on a batch sampled as the run samples it, demo share
included) and prints torch.profiler's top operators by self CPU time. The baseline in the
same run is primitive SAC+HER's update with the same demos (``profile.primitive_experiment``,
``fetch_pick_and_place_demos``: the ``training`` suite's primitive arm), so the last line reads
``profile ms per update: latent=<x> primitive=<y> ratio=<x/y>``.

Usage (options: the ``profile:`` block of ``conf/benchmark.yaml``):
    python scripts/benchmark.py profile                                   # the Fetch preset
    python scripts/benchmark.py profile profile.rows=40
    python scripts/benchmark.py profile "profile.overrides=['action_space=primitive']"
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable, Mapping
from typing import Any

from tensordict import TensorDictBase

from benchmarks.training import compose_config


def _fill(run: Any, transitions: int) -> float:
    """Collect random-latent batches into ``run``'s replay buffer; the mean macro length."""
    from easrl.train.builders import make_collector

    collector = make_collector(run.cfg, run.choices, run.env, run.agent.actor, run.progress)
    steps = decisions = 0
    try:
        for batch in collector:
            for part in run.relabel(batch):
                run.replay.extend(part)
            lengths = batch.get(("next", "chunk_length"), None)
            steps += int(lengths.sum()) if lengths is not None else batch.numel()
            decisions += batch.numel()
            if len(run.replay) >= transitions:
                break
    finally:
        collector.shutdown()
    return steps / max(decisions, 1)


def _ms_per_call(fn: Callable[[], Any], calls: int) -> float:
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    return 1e3 * (time.perf_counter() - start) / max(calls, 1)


def _macro_features(agent: Any) -> Any:
    """The critics' :class:`~easrl.agents.networks.MacroFeatures` (``None`` without one)."""
    from easrl.agents.networks import MacroFeatures

    critic = getattr(getattr(agent, "loss", None), "qvalue_network", None)
    found = (
        [m for m in critic.modules() if isinstance(m, MacroFeatures)] if critic is not None else []
    )
    return found[0] if found else None


Variant = tuple[Callable[[], None], Callable[[], None]]
"""``(switch on, switch back)`` of one way to run the same update."""


def _variants(agent: Any) -> dict[str, Variant]:
    """The preset's update as configured and, where it applies, with every latent decoded
    whole (``algo.critic.decode_horizon=null``) and with behaviour cloning in a pass of its own
    (``algo.demos.bc_fused=false``): the same updates, switched on the built agent."""
    noop = lambda: None  # noqa: E731
    out: dict[str, Variant] = {"as configured": (noop, noop)}
    features = _macro_features(agent)
    if features is not None and features.horizon is not None:
        horizon = features.horizon

        def whole() -> None:
            features.horizon = None

        def cut() -> None:
            features.horizon = horizon

        out["whole decode"] = (whole, cut)
    bc, loss = getattr(agent, "bc", None), getattr(agent, "loss", None)
    if bc is not None and getattr(loss, "behaviour_cloning", None) is bc:

        def own() -> None:
            loss.behaviour_cloning = None

        def fused() -> None:
            loss.behaviour_cloning = bc

        out["own-pass BC"] = (own, fused)
    return out


def _alternating(
    update: Callable[[], None], variants: Mapping[str, Variant], updates: int, rounds: int
) -> dict[str, float]:
    """Median ms per update of each variant over ``rounds`` rounds of ``updates`` updates,
    the variants taking turns within each round (so a load that drifts hits them alike)."""
    times: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(max(int(rounds), 1)):
        for name, (on, back) in variants.items():
            on()
            try:
                times[name].append(_ms_per_call(update, updates))
            finally:
                back()
    return {name: statistics.median(values) for name, values in times.items()}


def time_arm(
    overrides: list[str], transitions: int, updates: int, profiled: bool, rounds: int = 1
) -> dict[str, Any]:
    """Build the run of ``overrides``, fill its replay, time ``updates`` updates per round
    (medians over ``rounds`` rounds, the variants of :func:`_variants` alternating) and, with
    ``profiled``, profile as many more; ms per update and per sampled batch, macro length."""
    from torch.profiler import ProfilerActivity, profile

    from easrl.train.builders import make_run
    from easrl.train.decoder_builder import action_space_of, make_decoder

    cfg = compose_config(overrides)
    if cfg.algo.name != "sac":
        raise SystemExit("[easrl] profile times SAC updates; this preset is PPO")
    low, high, dim = action_space_of(cfg)
    decoder, info = make_decoder(cfg, low, high, dim, progress=False)
    with tempfile.TemporaryDirectory() as run_dir:
        run = make_run(cfg, run_dir, decoder, info)
        macro = _fill(run, transitions)
        batch_size = int(cfg.algo.batch_size)

        def sample() -> TensorDictBase:
            if run.demo_replay is None:
                return run.replay.sample(batch_size)
            return run.demo_replay.sample(run.replay, batch_size)

        def update() -> None:
            run.agent.update(sample(), diagnostics=False)

        _ms_per_call(update, 2)  # warm-up: allocator, lazy init
        variants = _variants(run.agent)
        timed = _alternating(update, variants, updates, rounds)
        out: dict[str, Any] = {
            "update_ms": timed.pop("as configured"),
            "sample_ms": _ms_per_call(sample, updates),
            "macro_length": macro,
            "replay": len(run.replay),
            "batch_size": batch_size,
            "profile": None,
            "whole_decode_ms": timed.get("whole decode"),
            "own_pass_bc_ms": timed.get("own-pass BC"),
            "rounds": rounds,
        }
        features = _macro_features(run.agent)
        if features is not None and features.horizon is not None:
            out["decode_horizon"] = features.horizon
        if profiled:
            with profile(activities=[ProfilerActivity.CPU]) as prof:
                for _ in range(updates):
                    update()
            out["profile"] = prof.key_averages()
    return out


def main(options: Mapping[str, Any], quick: bool = False) -> dict[str, float]:
    """Profile the preset's update with the ``profile:`` options of ``conf/benchmark.yaml``;
    the baseline: SAC+HER with the same demos (``profile.primitive_experiment``)."""
    from benchmarks.training import preset_overrides

    updates = 3 if quick else int(options["updates"])
    transitions = 300 if quick else int(options["replay"])
    rounds = 1 if quick else int(options.get("rounds", 5))
    latent = time_arm(
        [*preset_overrides(options), "action_space=latent"],
        transitions,
        updates,
        profiled=True,
        rounds=rounds,
    )
    primitive_options = {**options, "experiment": options["primitive_experiment"]}
    primitive = time_arm(
        [*preset_overrides(primitive_options), "action_space=primitive"],
        transitions,
        updates,
        False,
        rounds=rounds,
    )
    print(
        f"latent preset: replay {latent['replay']} transitions, mean macro length "
        f"{latent['macro_length']:.1f} env steps; {updates} updates of {latent['batch_size']}, "
        f"{latent['update_ms']:.1f} ms each ({latent['sample_ms']:.1f} ms of it sampling)"
    )
    print(
        latent["profile"].table(
            sort_by="self_cpu_time_total", row_limit=int(options["rows"]), max_name_column_width=50
        )
    )
    if latent["whole_decode_ms"] is not None:
        print(
            f"decode horizon {latent['decode_horizon']}: {latent['update_ms']:.1f} ms per update "
            f"against {latent['whole_decode_ms']:.1f} decoding every latent whole "
            f"(algo.critic.decode_horizon=null; same run, medians of {latent['rounds']} "
            f"alternating rounds): "
            f"{latent['whole_decode_ms'] / max(latent['update_ms'], 1e-9):.2f}x"
        )
    for arm, name in ((latent, "latent"), (primitive, "primitive")):
        if arm.get("own_pass_bc_ms") is not None:
            print(
                f"{name} behaviour cloning inside the actor loss's pass (algo.demos.bc_fused): "
                f"{arm['update_ms']:.1f} ms per update against {arm['own_pass_bc_ms']:.1f} with "
                f"a pass of its own: {arm['own_pass_bc_ms'] / max(arm['update_ms'], 1e-9):.2f}x"
            )
    ratio = latent["update_ms"] / max(primitive["update_ms"], 1e-9)
    print(
        f"profile ms per update: latent={latent['update_ms']:.1f} "
        f"primitive={primitive['update_ms']:.1f} ratio={ratio:.2f}"
    )
    return {"latent_ms": latent["update_ms"], "primitive_ms": primitive["update_ms"]}
