"""Build (or reuse) the decoder a run needs: demos -> segmentation -> fitted decoder.

Each artifact is cached under ``artifacts_dir`` in a folder named after a hash of the
config that produced it (and of the artifacts it was made from), so a second run with the
same settings reuses it and a changed setting rebuilds only what depends on it::

    artifacts/demos/<demo_env>-<hash>/          DemoDataset (memmap + meta.json)
    artifacts/decoders/<kind>-<hash>.pt         decoder checkpoint (easrl.decoders.base format)
    artifacts/decoders/<kind>-<hash>.json       its build report (segmentation, scores)
    artifacts/priors/prior-<demo_env>-<hash>.pt  a learned skill prior p(z|s) of a decoder
    artifacts/priors/prior-<demo_env>-<hash>.json its fit report (held-out log-likelihood)

Non-learned action spaces (``action_repeat``, ``raw_chunk``) are built directly;
``primitive`` needs no decoder.

Examples:
    >>> from easrl.decoders.build import config_hash
    >>> config_hash({"a": 1, "b": [1, 2]}) == config_hash({"b": [1, 2], "a": 1})
    True
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from easrl.decoders.base import ActionSequenceDecoder, load_decoder
from easrl.decoders.baselines import (
    build_fixed_window_dataset,
    build_segment_library,
    train_fixed_vae,
    train_vae,
)
from easrl.decoders.favae import FAVAEConfig, evaluate_decoder, train_favae
from easrl.demos.macro import build_macro_dataset
from easrl.demos.segmentation import SegmentationConfig, check_episodes, segment_episodes
from easrl.errors import DatasetError
from easrl.locks import cache_entry_lock

DECODER_KINDS = ("favae", "vae", "fixed_vae", "segment_library")
"""The learned decoder kinds :func:`build_decoder_from_demos` builds."""

PIPELINE_VERSION = 1  # bump to invalidate every cached artifact


def config_hash(obj: Any, n: int = 10) -> str:
    """A short, order-independent hash of a plain-typed config."""
    text = json.dumps(obj, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:n]


def _log(msg: str, progress: bool) -> None:
    if progress:
        print(f"[easrl.decoders.build] {msg}", flush=True)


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
    from easrl.demos.dataset import DemoDataset, collect_demos
    from easrl.envs import EXPERT_REVISIONS, make_env, make_expert

    key = {
        "v": PIPELINE_VERSION,
        "env": env_name,
        "n_episodes": int(n_episodes),
        "seed": int(seed),
        "expert": dict(expert_kwargs or {}),
    }
    if env_name in EXPERT_REVISIONS:  # an expert whose demos changed: new cache entries
        key["expert_revision"] = EXPERT_REVISIONS[env_name]
    path = Path(artifacts_dir) / "demos" / f"{env_name}-{config_hash(key)}"
    with cache_entry_lock(path):  # a second builder waits, then reuses it
        _remove_stale_partial(path)
        if (path / "meta.json").exists():
            _log(f"reusing demos {path}", progress)
            return DemoDataset.load(path), path
        _log(f"collecting {n_episodes} demos of {env_name} -> {path}", progress)
        env = make_env(env_name, seed=int(seed))
        expert = make_expert(env_name, env=env, **dict(expert_kwargs or {}))
        demos = collect_demos(env, expert, int(n_episodes), int(seed), progress=progress)
        env.close()
        try:  # atomic (temp folder + rename); its leftovers from a killed run are removed
            demos.save(path)
        except DatasetError:
            if not (path / "meta.json").exists():
                raise
            return DemoDataset.load(path), path  # a concurrent run finished first: keep its copy
        return demos, path


def _remove_stale_partial(path: Path) -> None:
    """Remove ``<path>.partial``, the folder older easrl versions saved before renaming it
    into place: one left by a killed run would otherwise stay forever."""
    from easrl.checkpoint import STALE_TEMP_AGE_S

    partial = path.with_name(path.name + ".partial")
    try:
        if partial.is_dir() and time.time() - partial.stat().st_mtime > STALE_TEMP_AGE_S:
            shutil.rmtree(partial, ignore_errors=True)
    except OSError:
        pass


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
        from easrl.decoders.favae import default_units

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
    :func:`easrl.decoders.baselines.build_decoder_from_demos` (segmentation + fit) and
    caches the checkpoint keyed by the demo key and the whole decoder config.

    With ``action_dim`` given, a FAVAE ``model.units`` of ``None`` is first resolved to
    :func:`easrl.decoders.favae.default_units`, so ``units=null`` and the same units written out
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
    with cache_entry_lock(out):  # a second builder waits, then reuses it
        if out.exists():
            _log(f"reusing decoder {out}", progress)
            return load_decoder(out), {"path": str(out), "cached": True, "kind": kind}
        start = time.perf_counter()
        demos, demo_path = ensure_demos(
            demo_env, n_demos, demo_seed, artifacts_dir, progress=progress
        )
        from easrl.decoders.build import build_decoder_from_demos

        spec = demos.meta.get("action_spec", {})
        low = demos.meta.get("action_low", spec.get("low", -1.0))
        high = demos.meta.get("action_high", spec.get("high", 1.0))
        from easrl.demos.dataset import check_action_bounds

        check_action_bounds(demos.action_episodes(), low, high, str(demo_path))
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
        from easrl.decoders.base import save_decoder

        seconds = time.perf_counter() - start
        meta = {"demos": str(demo_path), "decoder_config": decoder_cfg, "build_seconds": seconds}
        if report.get("cut_points") is not None:  # the segments a learned prior is fitted on
            meta["cut_points"] = report["cut_points"]
        save_decoder(decoder, out, meta=meta)
        decoder.checkpoint_meta = dict(meta)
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


def build_decoder_from_demos(
    episodes: Sequence[Tensor],
    kind: str = "favae",
    segmentation: SegmentationConfig | Mapping[str, Any] | None = None,
    model: FAVAEConfig | Mapping[str, Any] | None = None,
    max_length: int | None = None,
    window: int = 10,
    stride: int | None = None,
    max_segments: int | None = 64,
    val_fraction: float = 0.1,
    action_low: float | Sequence[float] | Tensor = -1.0,
    action_high: float | Sequence[float] | Tensor = 1.0,
    true_phases: Sequence[Tensor] | None = None,
    progress: bool = True,
    log_fn: Callable[[dict[str, float]], None] | None = None,
) -> tuple[ActionSequenceDecoder, dict[str, Any]]:
    """Demos -> (segmentation ->) macro dataset -> trained decoder of ``kind``.

    Args:
        episodes: ``[T_i, A]`` action sequences in env units.
        kind: ``"favae"``, ``"vae"``, ``"fixed_vae"`` or ``"segment_library"``.
        segmentation: :class:`SegmentationConfig` or its fields (not used by ``fixed_vae``).
        model: :class:`FAVAEConfig` or its fields (VAE kinds).
        max_length: ``L_max`` of the macro dataset (default: longest segment).
        window, stride: ``fixed_vae`` windows.
        max_segments: ``segment_library`` size cap (``None``: all segments).
        val_fraction: share of *demos* held out for the report's ``val`` scores.
        action_low, action_high: the env's action bounds.
        true_phases: optional ground-truth phase labels per episode; adds segmentation
            precision / recall (±3 steps) to the report.
        progress: tqdm bars.
        log_fn: training-loss callback (see :func:`~easrl.decoders.favae.train_favae`).

    Returns:
        ``(decoder, report)``; the report is plain-typed (JSON-able) and holds
        ``segmentation`` (cut counts, timing, scores), ``cut_points`` (per episode; not for
        ``fixed_vae``), ``dataset`` (summary text),
        ``train`` / ``val`` scores and ``train_seconds``; ``history`` for VAE kinds.

    Examples:
        >>> import torch
        >>> episodes = [torch.rand(30, 2) * 2 - 1 for _ in range(4)]  # 4 demos, 2-D actions
        >>> decoder, report = build_decoder_from_demos(
        ...     episodes, segmentation={"epochs": 3, "extra_windows": []},
        ...     model={"units": [2, 1], "epochs": 1}, progress=False)  # tiny, for speed
        >>> decoder.kind, decoder.latent_dim, len(report["cut_points"])
        ('favae', 3, 4)
        >>> actions, lengths = decoder.decode(torch.zeros(5, decoder.latent_dim))
        >>> actions.shape[-1], bool((lengths >= 1).all())
        (2, True)
    """
    from easrl.demos.segmentation import cut_point_scores, switch_points

    if kind not in DECODER_KINDS:
        raise ValueError(f"unknown decoder kind {kind!r}; choose one of {DECODER_KINDS}")
    seg_cfg = (
        segmentation
        if isinstance(segmentation, SegmentationConfig)
        else SegmentationConfig.from_dict(dict(segmentation or {}))
    )
    fa_cfg = model if isinstance(model, FAVAEConfig) else FAVAEConfig.from_dict(dict(model or {}))
    episodes = check_episodes(episodes)
    report: dict[str, Any] = {"kind": kind}
    start = time.perf_counter()
    if kind == "fixed_vae":
        dataset = build_fixed_window_dataset(episodes, window, stride, action_low, action_high)
    else:
        seg = segment_episodes(episodes, seg_cfg, progress=progress)
        report["cut_points"] = [[int(c) for c in cuts] for cuts in seg.cut_points]
        seg_report = seg.to_json()
        seg_report.pop("cut_points")
        seg_report["mean_cuts"] = sum(seg_report.pop("n_cuts")) / len(episodes)
        seg_report.pop("episode_lengths")
        if true_phases is not None:
            truth = [switch_points(p) for p in true_phases]
            seg_report["scores"] = cut_point_scores(seg.cut_points, truth, tolerance=3)
        report["segmentation"] = seg_report
        dataset = build_macro_dataset(episodes, seg.cut_points, max_length, action_low, action_high)
    report["dataset"] = dataset.summary()
    if progress:
        print(report["dataset"])
    train, val = dataset.split(val_fraction, seed=fa_cfg.seed)
    if kind == "segment_library":
        decoder: ActionSequenceDecoder = build_segment_library(train, max_segments, fa_cfg.seed)
        report["train"] = evaluate_decoder(decoder, train)
        report["val"] = evaluate_decoder(decoder, val) if len(val) else None
    else:
        trainer = {"favae": train_favae, "vae": train_vae, "fixed_vae": train_fixed_vae}[kind]
        decoder, fit = trainer(train, fa_cfg, progress, log_fn, val)
        report.update(fit)
    report["total_seconds"] = time.perf_counter() - start
    report["segmentation_config"] = asdict(seg_cfg)
    return decoder, report


PRIOR_PIPELINE_VERSION = 1  # bump to refit every cached prior


def decoder_fingerprint(decoder: ActionSequenceDecoder) -> str:
    """A content hash of a decoder's kind, config and weights (a prior's cache key).

    Examples:
        >>> from easrl.decoders import RawChunkDecoder
        >>> a = decoder_fingerprint(RawChunkDecoder(action_dim=2, chunk_length=3))
        >>> a == decoder_fingerprint(RawChunkDecoder(action_dim=2, chunk_length=3))
        True
    """
    from easrl.checkpoint import content_hash

    state = {k: v.detach().cpu() for k, v in decoder.state_dict().items()}
    return content_hash({"kind": decoder.kind, "config": decoder.config(), "state": state})


def demo_observation_size(demos: Any, key: str = "observation") -> int:
    """The feature size of the demos' recorded ``key`` (a learned prior reads it).

    Raises:
        DatasetError: the demos did not record ``key``.
    """
    if key not in demos.td.keys():
        raise DatasetError(
            f"the demos record no {key!r} (only {sorted(map(str, demos.td.keys()))}); "
            "re-record them with easrl's collect_demos or use algo.prior.kind=standard"
        )
    return int(demos.td.get(key).shape[-1])


def check_prior_observations(demo_size: int, target_size: int, demo_env: str, env: str) -> None:
    """Refuse a learned prior whose demos saw other observations than the target env gives.

    Examples:
        >>> check_prior_observations(25, 25, "FetchPickAndPlace", "FetchPush")
        >>> try:
        ...     check_prior_observations(25, 10, "FetchPickAndPlace", "FetchReach")
        ... except ValueError as err:
        ...     print(str(err)[:65])
        algo.prior.kind=learned: the demos of FetchPickAndPlace have 25-d
    """
    from easrl.errors import SpecMismatchError

    if int(demo_size) != int(target_size):
        raise SpecMismatchError(
            f"algo.prior.kind=learned: the demos of {demo_env} have {demo_size}-d observations "
            f"but {env} gives {target_size}-d ones, so a prior fitted on them cannot read this "
            f"env's states; use algo.prior.kind=standard, or algo.demos.env={env} (a prior on "
            "its own demos)"
        )


def prior_cache_path(
    decoder: ActionSequenceDecoder,
    demo_env: str,
    n_demos: int,
    demo_seed: int,
    artifacts_dir: str | Path,
    fit: Mapping[str, Any] | None = None,
) -> Path:
    """Where :func:`ensure_prior` caches the prior of ``decoder`` on these demos.

    The key holds the decoder's content hash, the demos' settings and the fit settings.
    """
    from easrl.decoders.skill_prior import PriorFitConfig

    fit_cfg = asdict(PriorFitConfig(**dict(fit or {})))
    key = config_hash(
        {
            "v": PRIOR_PIPELINE_VERSION,
            "decoder": decoder_fingerprint(decoder),
            "demos": {"env": demo_env, "n_episodes": int(n_demos), "seed": int(demo_seed)},
            "fit": fit_cfg,
        }
    )
    return Path(artifacts_dir) / "priors" / f"prior-{demo_env}-{key}.pt"


def recorded_cut_points(
    decoder: ActionSequenceDecoder, demo_path: str | Path, n_episodes: int
) -> list[list[int]] | None:
    """The cut points the decoder's build recorded, if they are cuts of these demos.

    ``None`` when the decoder recorded none, was fitted on other demos (its ``meta["demos"]``
    names another folder: e.g. FetchReach's demos under a pick-and-place decoder), or
    recorded another number of episodes.

    Examples:
        >>> from easrl.decoders.simple import RawChunkDecoder
        >>> dec = RawChunkDecoder(action_dim=2, chunk_length=3)
        >>> dec.checkpoint_meta = {"demos": "artifacts/demos/A-1", "cut_points": [[2], [3]]}
        >>> recorded_cut_points(dec, "artifacts/demos/A-1", 2)
        [[2], [3]]
        >>> recorded_cut_points(dec, "artifacts/demos/B-2", 2) is None
        True
    """
    meta = getattr(decoder, "checkpoint_meta", None) or {}
    cuts, fitted_on = meta.get("cut_points"), meta.get("demos")
    if cuts is None or len(cuts) != int(n_episodes):
        return None
    if fitted_on is not None and Path(str(fitted_on)).name != Path(str(demo_path)).name:
        return None
    return [list(map(int, c)) for c in cuts]


def ensure_prior(
    decoder: ActionSequenceDecoder,
    demo_env: str,
    n_demos: int,
    demo_seed: int,
    artifacts_dir: str | Path,
    target_obs_size: int | None = None,
    target_env: str = "the target env",
    segmentation: SegmentationConfig | Mapping[str, Any] | None = None,
    fit: Mapping[str, Any] | None = None,
    progress: bool = True,
):
    """The learned skill prior ``p(z | s)`` of ``decoder`` on ``demo_env``'s demos, fitted once.

    Each demo segment (the cut points the decoder's build recorded when ``demo_env``'s demos
    are its own; else the segmentation run on them with ``segmentation``, the decoder's own
    settings by default, e.g. for FetchReach's demos under a pick-and-place decoder) gives
    one pair (segment start observation, the decoder's posterior of the segment);
    :func:`easrl.decoders.skill_prior.fit_prior` fits the prior on them and reports its held-out
    log-likelihood. The prior is cached under ``artifacts_dir/priors`` (keyed by
    :func:`prior_cache_path`) with its fit report beside it (``.json``). Fitting draws
    nothing from the global random streams.

    Args:
        target_obs_size: the ``"observation"`` size of the env the prior is for; checked
            against the demos' before anything is fitted.

    Returns:
        ``(prior, info)``; ``info`` has ``path``, ``cached``, ``held_out`` (the fit
        report's held-out scores) and ``fit_seconds`` when it was fitted now.

    Raises:
        SpecMismatchError: the demos' observations differ from the target env's, or the
            decoder has no encoder.
    """
    from easrl.decoders.skill_prior import (
        PriorFitConfig,
        fit_prior,
        load_prior,
        prior_pairs,
        save_prior,
    )
    from easrl.demos.segmentation import segment_episodes

    path = prior_cache_path(decoder, demo_env, n_demos, demo_seed, artifacts_dir, fit)
    with cache_entry_lock(path):  # a second builder waits, then reuses it
        if path.exists():
            prior = load_prior(path)
            if target_obs_size is not None:
                check_prior_observations(prior.obs_dim, target_obs_size, demo_env, target_env)
            _log(f"reusing prior {path}", progress)
            held = (prior.checkpoint_meta.get("report") or {}).get("held_out")
            return prior, {"path": str(path), "cached": True, "held_out": held}
        start = time.perf_counter()
        demos, demo_path = ensure_demos(
            demo_env, n_demos, demo_seed, artifacts_dir, progress=progress
        )
        demo_size = demo_observation_size(demos)
        if target_obs_size is not None:
            check_prior_observations(demo_size, target_obs_size, demo_env, target_env)
        if not hasattr(getattr(decoder, "model", None), "encode"):
            from easrl.errors import SpecMismatchError

            raise SpecMismatchError(
                f"a learned prior needs a decoder with an encoder (favae, vae), not "
                f"{decoder.kind!r}; use algo.prior.kind=standard"
            )
        actions = demos.action_episodes()
        meta = getattr(decoder, "checkpoint_meta", None) or {}
        cut_points = recorded_cut_points(decoder, demo_path, len(actions))
        if cut_points is None:
            seg_settings = segmentation
            if seg_settings is None:
                seg_settings = (meta.get("decoder_config") or {}).get("segmentation")
            seg_cfg = (
                seg_settings
                if isinstance(seg_settings, SegmentationConfig)
                else SegmentationConfig.from_dict(dict(seg_settings or {}))
            )
            _log(
                f"segmenting the {demo_env} demos for the prior (no recorded cuts of them)",
                progress,
            )
            cut_points = segment_episodes(actions, seg_cfg, progress=progress).cut_points
        observations = [
            o.float()
            for o in torch.split(demos.td.get("observation"), [a.shape[0] for a in actions])
        ]
        pairs = prior_pairs(actions, observations, cut_points, decoder)
        fit_cfg = PriorFitConfig(**dict(fit or {}))
        _log(f"fitting a skill prior on {len(pairs)} demo segments -> {path}", progress)
        prior, report = fit_prior(pairs, fit_cfg)
        seconds = time.perf_counter() - start
        record = {"demos": str(demo_path), "report": report, "fit_seconds": seconds}
        path.parent.mkdir(parents=True, exist_ok=True)
        save_prior(prior, path, meta=record)
        prior.checkpoint_meta = record
        path.with_suffix(".json").write_text(json.dumps(record, indent=2, default=str))
        held = report.get("held_out")
        if progress and held:
            print(
                f"[easrl.decoders.build] prior held-out log-likelihood {held['log_lik']:.2f} nats "
                f"per segment (N(0, I): {held['log_lik_standard']:.2f}; state-free Gaussian: "
                f"{held['log_lik_marginal']:.2f})",
                flush=True,
            )
        info = {
            "path": str(path),
            "cached": False,
            "held_out": held,
            "fit_seconds": round(seconds, 2),
        }
        return prior, info
