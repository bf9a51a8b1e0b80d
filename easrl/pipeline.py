"""Build (or reuse) the decoder a run needs: demos -> segmentation -> fitted decoder.

Each artifact is cached under ``artifacts_dir`` in a folder named after a hash of the
config that produced it (and of the artifacts it was made from), so a second run with the
same settings reuses it and a changed setting rebuilds only what depends on it::

    artifacts/demos/<demo_env>-<hash>/          DemoDataset (memmap + meta.json)
    artifacts/decoders/<kind>-<hash>.pt         decoder checkpoint (easrl.decoder format)
    artifacts/decoders/<kind>-<hash>.json       its build report (segmentation, scores)

Non-learned action spaces (``action_repeat``, ``raw_chunk``) are built directly;
``primitive`` needs no decoder.

Examples:
    >>> from easrl.pipeline import config_hash
    >>> config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})
    True
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from easrl.decoder import ActionRepeatDecoder, ActionSequenceDecoder, RawChunkDecoder, load_decoder

PIPELINE_VERSION = 1  # bump to invalidate every cached artifact


def config_hash(obj: Any, n: int = 10) -> str:
    """A short, order-independent hash of a plain-typed config."""
    text = json.dumps(obj, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def _log(msg: str, progress: bool) -> None:
    if progress:
        print(f"[easrl.pipeline] {msg}", flush=True)


def ensure_demos(
    env_name: str,
    n_episodes: int,
    seed: int,
    artifacts_dir: str | Path,
    expert_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
):
    """The demo dataset of ``env_name``'s scripted expert, collected once and cached.

    Returns:
        ``(DemoDataset, path)``.
    """
    from easrl.data import DemoDataset, collect_demos
    from easrl.envs import make_env, make_expert

    key = {
        "v": PIPELINE_VERSION,
        "env": env_name,
        "n_episodes": int(n_episodes),
        "seed": int(seed),
        "expert": dict(expert_kwargs or {}),
    }
    path = Path(artifacts_dir) / "demos" / f"{env_name}-{config_hash(key)}"
    if (path / "meta.json").exists():
        _log(f"reusing demos {path}", progress)
        return DemoDataset.load(path), path
    _log(f"collecting {n_episodes} demos of {env_name} -> {path}", progress)
    env = make_env(env_name, seed=int(seed))
    expert = make_expert(env_name, env=env, **dict(expert_kwargs or {}))
    demos = collect_demos(env, expert, int(n_episodes), int(seed), progress=progress)
    tmp = path.with_name(path.name + ".partial")
    demos.save(tmp)
    if path.exists():  # a concurrent run finished first: keep its copy
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
        return DemoDataset.load(path), path
    tmp.rename(path)
    env.close()
    return demos, path


def build_simple_decoder(
    kind: str,
    action_dim: int,
    action_low: Any,
    action_high: Any,
    chunk_length: int = 4,
    max_repeat: int = 8,
) -> ActionSequenceDecoder:
    """The non-learned baselines' decoders.

    Examples:
        >>> build_simple_decoder("raw_chunk", 2, -1.0, 1.0, chunk_length=3).latent_dim
        6
    """
    if kind == "raw_chunk":
        return RawChunkDecoder(action_dim, chunk_length, action_low, action_high)
    if kind == "action_repeat":
        return ActionRepeatDecoder(action_dim, max_repeat, action_low, action_high)
    raise ValueError(f"{kind!r} is not a non-learned action space (raw_chunk, action_repeat)")


def _resolved_decoder_config(
    decoder_cfg: Mapping[str, Any], action_dim: int | None
) -> dict[str, Any]:
    """A copy of ``decoder_cfg`` with FAVAE's default latent units written out."""
    decoder_cfg = dict(decoder_cfg)
    model = decoder_cfg.get("model")
    if (
        action_dim is not None
        and decoder_cfg.get("kind", "favae") == "favae"
        and isinstance(model, Mapping)
        and model.get("units") is None
    ):
        from easrl.favae import default_units

        decoder_cfg["model"] = {**model, "units": default_units(int(action_dim))}
    return decoder_cfg


def ensure_decoder(
    decoder_cfg: Mapping[str, Any],
    demo_env: str,
    n_demos: int,
    demo_seed: int,
    artifacts_dir: str | Path,
    progress: bool = True,
    action_dim: int | None = None,
) -> tuple[ActionSequenceDecoder, dict[str, Any]]:
    """The learned decoder for ``decoder_cfg`` (C's ``conf/decoder`` keys), built once.

    Collects (or reuses) the demos, then runs
    :func:`easrl.baseline_decoders.build_decoder_from_demos` (segmentation + fit) and
    caches the checkpoint keyed by the demo key and the whole decoder config.

    With ``action_dim`` given, a FAVAE ``model.units`` of ``None`` is first resolved to
    :func:`easrl.favae.default_units`, so ``units=null`` and the same units written out
    share one cached decoder.

    Returns:
        ``(decoder, info)``; ``info`` has ``path``, ``cached`` (bool), ``build_seconds``,
        ``demos`` and the build ``report`` when it was built now.
    """
    decoder_cfg = _resolved_decoder_config(decoder_cfg, action_dim)
    kind = decoder_cfg.get("kind", "favae")
    demo_key = {
        "v": PIPELINE_VERSION,
        "env": demo_env,
        "n_episodes": int(n_demos),
        "seed": int(demo_seed),
    }
    key = config_hash({"demos": demo_key, "decoder": decoder_cfg})
    out = Path(artifacts_dir) / "decoders" / f"{kind}-{demo_env}-{key}.pt"
    if out.exists():
        _log(f"reusing decoder {out}", progress)
        return load_decoder(out), {"path": str(out), "cached": True, "kind": kind}
    start = time.perf_counter()
    demos, demo_path = ensure_demos(demo_env, n_demos, demo_seed, artifacts_dir, progress=progress)
    from easrl.baseline_decoders import build_decoder_from_demos

    spec = demos.meta.get("action_spec", {})
    low = demos.meta.get("action_low", spec.get("low", -1.0))
    high = demos.meta.get("action_high", spec.get("high", 1.0))
    kwargs = {k: v for k, v in decoder_cfg.items() if k != "kind"}
    _log(f"fitting a {kind} decoder on {len(demos.action_episodes())} demos -> {out}", progress)
    decoder, report = build_decoder_from_demos(
        demos.action_episodes(),
        kind=kind,
        action_low=low,
        action_high=high,
        true_phases=demos.phase_episodes(),
        progress=progress,
        **kwargs,
    )
    from easrl.decoder import save_decoder

    seconds = time.perf_counter() - start
    meta = {"demos": str(demo_path), "decoder_config": decoder_cfg, "build_seconds": seconds}
    save_decoder(decoder, out, meta=meta)
    out.with_suffix(".json").write_text(
        json.dumps({**meta, "report": report}, indent=2, default=str)
    )
    info = {
        "path": str(out),
        "cached": False,
        "kind": kind,
        "build_seconds": round(seconds, 2),
        "demos": str(demo_path),
    }
    return decoder, info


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
    from easrl.training import to_plain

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
