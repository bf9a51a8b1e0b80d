"""One run from a config: validate, build the decoder (cached), train, write ``metrics.json``."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import torch

from easrl.config import to_plain
from easrl.decoders.base import ActionSequenceDecoder, load_decoder
from easrl.decoders.build import ensure_decoder
from easrl.decoders.simple import build_simple_decoder
from easrl.envs import make_env
from easrl.train.trainer import Trainer


def decoder_for_run(
    cfg: Any, action_spec_low: Any, action_spec_high: Any, action_dim: int, progress: bool = True
) -> tuple[ActionSequenceDecoder | None, dict[str, Any]]:
    """The decoder a training config asks for (``None`` for primitive actions)."""
    space = cfg.action_space
    if space.kind == "primitive":
        return None, {"kind": "primitive"}
    if space.decoder_path:
        dec = load_decoder(space.decoder_path, expected_action_dim=action_dim)
        return dec, {"path": str(space.decoder_path), "cached": True, "kind": dec.kind}
    if space.kind in ("raw_chunk", "action_repeat"):
        dec = build_simple_decoder(
            space.kind,
            action_dim,
            action_spec_low,
            action_spec_high,
            chunk_length=int(space.chunk_length),
            max_repeat=int(space.max_repeat),
        )
        return dec, {"kind": space.kind}
    from easrl.config import to_plain

    decoder_cfg = to_plain(cfg.decoder)
    expected = {"latent": "favae"}.get(space.kind, space.kind)
    if decoder_cfg.get("kind") != expected:
        raise ValueError(
            f"action_space={space.name} needs decoder.kind={expected!r} but the decoder group "
            f"gives {decoder_cfg.get('kind')!r}; add decoder={expected} to the command line"
        )
    dec, info = ensure_decoder(
        decoder_cfg,
        cfg.env.demo_env,
        int(cfg.demos.n_episodes),
        int(cfg.demos.seed),
        cfg.artifacts_dir,
        progress=progress,
        action_dim=action_dim,
    )
    if dec.action_dim != action_dim:
        from easrl.errors import SpecMismatchError

        raise SpecMismatchError(
            f"the decoder decodes {dec.action_dim}-d actions but {cfg.env.name} takes "
            f"{action_dim}-d actions; set env.demo_env to a task with the same action space"
        )
    return dec, info


def write_metrics(run_dir: str | os.PathLike, metrics: dict[str, Any]) -> Path:
    """Write ``metrics.json`` in ``run_dir`` (atomically enough: temp file + rename)."""
    path = Path(run_dir) / "metrics.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(metrics, indent=2, default=str))
    os.replace(tmp, path)
    return path


def format_summary(summary: dict[str, Any]) -> str:
    """The end-of-run summary printed by ``scripts/train.py``."""
    dec = summary.get("decoder") or {}
    lines = [
        "",
        f"== easrl: {summary['env']} / {summary['algo']} / {summary['action_space']} "
        f"(seed {summary['seed']}) ==",
        f"  eval success rate   {summary['success_rate']:.3f}",
        f"  eval return         {summary['return_mean']:.2f}",
        f"  mean macro length   {summary['macro_length_mean']:.2f} env steps per policy step",
        f"  env steps           {summary['env_steps']} ({summary['policy_steps']} policy steps, "
        f"{summary['updates']} updates)",
        f"  wall time           {summary.get('total_wall_time_s', 0.0):.1f} s total, "
        f"{summary['train_wall_time_s']:.1f} s training",
    ]
    if dec.get("path"):
        how = "reused" if dec.get("cached") else f"built in {dec.get('build_seconds', 0):.1f} s"
        lines.append(f"  decoder             {dec['path']} ({how})")
    lines += [
        f"  logs                {summary['logs']}",
        f"  checkpoint          {summary['checkpoint']}",
        f"  metrics             {summary['run_dir']}/metrics.json",
    ]
    if summary.get("learning_curve"):
        lines.append(f"  learning curve      {summary['learning_curve']}")
    if summary.get("resumed"):
        lines.append(f"  resumed             {summary['resumed']} time(s)")
    return "\n".join(lines)


def run_from_config(cfg: Any, run_dir: str | os.PathLike, catch_errors: bool = False) -> dict:
    """Validate, build the decoder (cached), train, evaluate, write ``metrics.json``.

    Args:
        catch_errors: on an exception, write ``metrics.json`` with ``status: "error"`` and
            the traceback and return it instead of raising (one failed job of a sweep must
            not stop the others).
    """
    import traceback

    from easrl.config import validate
    from easrl.train.run import decoder_for_run

    start = time.perf_counter()
    try:
        validate(cfg)
        torch.set_num_threads(int(cfg.threads))
        probe = make_env(cfg.env.name, max_episode_steps=cfg.env.max_episode_steps)
        spec = probe.action_spec_unbatched
        low, high = spec.space.low.tolist(), spec.space.high.tolist()
        probe.close()
        decoder, info = decoder_for_run(cfg, low, high, int(spec.shape[-1]), progress=cfg.progress)
        summary = Trainer(cfg, run_dir, decoder, info).train()
        summary["total_wall_time_s"] = round(time.perf_counter() - start, 2)
        summary["config"] = to_plain(cfg)
        write_metrics(run_dir, summary)
        return summary
    except Exception as err:
        if not catch_errors:
            raise
        summary = {
            "status": "error",
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(),
            "total_wall_time_s": round(time.perf_counter() - start, 2),
            "run_dir": str(run_dir),
        }
        write_metrics(run_dir, summary)
        return summary
