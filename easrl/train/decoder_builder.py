"""The decoder a run acts through: built from the action space, loaded, or fitted and cached.

:func:`make_decoder` returns the decoder a training config asks for (``None`` for
primitive actions) with its record (where it came from, its content fingerprint);
:func:`apply_min_macro_length` sets its macro-length floor.

Examples:
    >>> from easrl.config import ActionSpaceConfig, TrainConfig
    >>> cfg = TrainConfig(action_space=ActionSpaceConfig(name="raw_chunk", kind="raw_chunk",
    ...     chunk_length=3))
    >>> decoder, info = make_decoder(cfg, [-1.0] * 4, [1.0] * 4, 4)
    >>> decoder.kind, decoder.max_length, info["kind"]
    ('raw_chunk', 3, 'raw_chunk')
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from easrl.config import TrainConfig, to_plain
from easrl.decoders.base import ActionSequenceDecoder
from easrl.envs import make_env as make_task_env
from easrl.train.demo_builders import check_prior_fits_env, make_prior

SIMPLE_DECODERS = ("raw_chunk", "action_repeat")  # built from the action space, not learned


def action_space_of(cfg: TrainConfig) -> tuple[list[float], list[float], int]:
    """``(low, high, dim)`` of the task's primitive actions (from a probe env)."""
    probe = make_task_env(cfg.env.name, max_episode_steps=cfg.env.max_episode_steps)
    spec = probe.action_spec_unbatched
    low, high = spec.space.low.tolist(), spec.space.high.tolist()
    probe.close()
    return low, high, int(spec.shape[-1])


def make_decoder(
    cfg: TrainConfig,
    action_low: list[float],
    action_high: list[float],
    action_dim: int,
    progress: bool = True,
    decoder_path: str | os.PathLike | None = None,
) -> tuple[ActionSequenceDecoder | None, dict[str, Any]]:
    """The decoder a training config asks for (``None`` for primitive actions) and its record.

    ``action_low``, ``action_high``, ``action_dim``: the task's primitive action box
    (:func:`action_space_of`). A saved decoder is loaded from ``decoder_path`` (the one a
    checkpoint recorded) or ``action_space.decoder_path``; the non-learned baselines are
    built from the action space; learned decoders come from the artifact cache (built on
    first use, see :func:`easrl.decoders.build.ensure_decoder`).
    """
    from easrl.decoders.base import load_decoder
    from easrl.decoders.build import ensure_decoder
    from easrl.decoders.simple import build_simple_decoder
    from easrl.errors import SpecMismatchError

    space = cfg.action_space
    if space.kind == "primitive":
        return None, {"kind": "primitive"}
    learned_prior = cfg.algo.prior.kind == "learned"
    if learned_prior:  # refuse before anything is fitted
        check_prior_fits_env(cfg, progress)
    path = decoder_path or space.decoder_path
    if path:
        dec = load_decoder(path, expected_action_dim=action_dim)
        info = {"path": str(path), "cached": True, "kind": dec.kind}
        if learned_prior:
            info["prior"] = make_prior(cfg, dec, progress=progress)[1]
        return dec, identified(dec, info)
    if space.kind in SIMPLE_DECODERS:
        dec = build_simple_decoder(
            space.kind,
            action_dim,
            action_low,
            action_high,
            chunk_length=int(space.chunk_length),
            max_repeat=int(space.max_repeat),
        )
        return dec, identified(dec, {"kind": space.kind})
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
        raise SpecMismatchError(
            f"the decoder decodes {dec.action_dim}-d actions but {cfg.env.name} takes "
            f"{action_dim}-d actions; set env.demo_env to a task with the same action space"
        )
    if learned_prior:  # fitted once with the decoder, cached beside it
        info = {**info, "prior": make_prior(cfg, dec, progress=progress)[1]}
    return dec, identified(dec, info)


def apply_min_macro_length(cfg: TrainConfig, decoder: ActionSequenceDecoder | None) -> None:
    """Set ``decoder.min_length`` to ``action_space.min_macro_length`` (the env's transform
    and the critic's macro features then execute and score the same floored macros).

    Raises:
        ValueError: the floor exceeds the decoder's longest macro action.

    Examples:
        >>> from easrl.config import ActionSpaceConfig, TrainConfig
        >>> from easrl.decoders import ActionRepeatDecoder
        >>> dec = ActionRepeatDecoder(action_dim=2, max_repeat=8)
        >>> apply_min_macro_length(TrainConfig(action_space=ActionSpaceConfig(
        ...     min_macro_length=3)), dec)
        >>> dec.min_length
        3
    """
    if decoder is None:
        return
    floor = int(cfg.action_space.min_macro_length)
    if floor > decoder.max_length:
        raise ValueError(
            f"action_space.min_macro_length={floor} exceeds the decoder's longest macro "
            f"action ({decoder.max_length} env steps); use a value in [1, {decoder.max_length}]"
        )
    decoder.min_length = floor


def identified(decoder: ActionSequenceDecoder, info: dict[str, Any]) -> dict[str, Any]:
    """``info`` with the decoder file's absolute path and the decoder's fingerprint.

    The fingerprint is the content hash of the decoder's kind, config and weights: a run
    resumed or evaluated from another folder finds the file, and a checkpoint refuses a
    decoder other than the one it was trained with (:func:`easrl.train.checkpointing.load`).

    Examples:
        >>> from easrl.decoders import RawChunkDecoder
        >>> a = identified(RawChunkDecoder(2, 3), {"kind": "raw_chunk"})["fingerprint"]
        >>> a == identified(RawChunkDecoder(2, 3), {})["fingerprint"], a.startswith("sha256:")
        (True, True)
    """
    from easrl.checkpoint import content_hash

    out = dict(info)
    if out.get("path"):
        out["path"] = str(Path(out["path"]).resolve())
    state = {k: v.detach().cpu() for k, v in decoder.state_dict().items()}
    out["fingerprint"] = content_hash(
        {"kind": decoder.kind, "config": decoder.config(), "state": state}
    )
    return out
