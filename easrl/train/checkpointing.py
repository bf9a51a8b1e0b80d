"""A run's checkpoint: what it holds, writing and reading it, resuming, rebuilding a run from it.

The format ``easrl.train/1`` is one ``torch.save``'d dict (read back with
``weights_only=True``):

* ``format``, ``config`` (the plain config), ``state`` (the progress counters),
  ``history`` (the evaluation rows), ``wandb_id``, ``decoder`` (where the decoder came from,
  and its learned prior's file and fit scores under ``"prior"``);
* ``modules`` and ``optimizers``: the agent's state dicts (a skill prior's weights are part
  of the actor's, frozen);
* ``prior``: ``None``, or the skill prior's ``kind``, ``config`` and content ``fingerprint``
  (checked after a load: the restored actor regularises toward the prior it trained with);
* ``rng``: torch's, NumPy's and Python's global generator states;
* off-policy runs only: ``buffer`` (the replay buffer), ``her_rng`` (the HER draws, ``None``
  without HER) and, with sub-macro relabelling, ``sub_macro_rng``.

A checkpoint is only loaded into a run of the same settings (:func:`load` names the ones that
differ); ``resume`` (:func:`resume`) picks which one a run continues from.

Examples:
    >>> import tempfile
    >>> from easrl.config import PPOConfig, TrainConfig, EnvConfig, ActionSpaceConfig
    >>> from easrl.train.builders import make_run
    >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly", goal_conditioned=False),
    ...     algo=PPOConfig(hidden=[8]), action_space=ActionSpaceConfig(name="primitive",
    ...     kind="primitive"))
    >>> run = make_run(cfg, tempfile.mkdtemp())
    >>> path = save(run)
    >>> again = restore_run(path.parent)
    >>> again.progress.resumed, sorted(state_dict(again))[:4]
    (1, ['config', 'decoder', 'format', 'history'])
"""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

from easrl.checkpoint import atomic_save, safe_load
from easrl.config import TrainConfig, config_differences, to_plain, upgrade_config
from easrl.errors import CheckpointError
from easrl.train.builders import RunParts, make_run
from easrl.train.decoder_builder import SIMPLE_DECODERS, action_space_of, make_decoder

CHECKPOINT_FORMAT = "easrl.train/1"
CHECKPOINT_NAME = "checkpoint.pt"
_NOT_RESUMING = (None, False, "", "false", "False")


def checkpoint_path(run_or_path: RunParts | str | os.PathLike) -> Path:
    """A run's checkpoint file, or the checkpoint of a run folder (a file stays itself)."""
    if isinstance(run_or_path, RunParts):
        return run_or_path.run_dir / CHECKPOINT_NAME
    path = Path(run_or_path)
    return path / CHECKPOINT_NAME if path.is_dir() else path


def rng_state() -> dict[str, Any]:
    """torch's, NumPy's and Python's global generator states (as tensors, lists, numbers)."""
    np_state = np.random.get_state()
    return {
        "torch": torch.get_rng_state(),
        "numpy": [np_state[0], torch.from_numpy(np_state[1].astype(np.int64)), *np_state[2:]],
        "python": random.getstate(),
    }


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`rng_state` returned."""
    torch.set_rng_state(state["torch"])
    name, keys, pos, has_gauss, cached = state["numpy"]
    np.random.set_state((name, keys.numpy().astype(np.uint32), pos, has_gauss, cached))
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))


def state_dict(run: RunParts) -> dict[str, Any]:
    """The checkpoint of ``run`` as it stands (format ``easrl.train/1``)."""
    agent = run.agent
    ckpt: dict[str, Any] = {
        "format": CHECKPOINT_FORMAT,
        "config": to_plain(run.cfg),
        "state": run.progress.state(),
        "history": list(run.history),
        "modules": {k: m.state_dict() for k, m in agent.modules().items()},
        "optimizers": {k: o.state_dict() for k, o in agent.optimizers.items()},
        "rng": rng_state(),
        "wandb_id": run.wandb_id,
        "decoder": dict(run.decoder_info),
        "prior": prior_record(agent),
    }
    if run.replay is not None:
        her, sub_macro = run.relabel.her, run.relabel.sub_macro
        ckpt["buffer"] = run.replay.state_dict()
        ckpt["her_rng"] = her.generator.get_state() if her is not None else None
        if sub_macro is not None:
            ckpt["sub_macro_rng"] = sub_macro.generator.get_state()
    return ckpt


def prior_record(agent: Any) -> dict[str, Any] | None:
    """``{"kind", "config", "fingerprint"}`` of the agent's skill prior, ``None`` without one.

    Examples:
        >>> from torchrl.data import Bounded
        >>> from easrl.agents.sac import make_sac
        >>> from easrl.config import SACConfig
        >>> from easrl.decoders.skill_prior import StandardNormalPrior
        >>> agent = make_sac({"observation": 3}, Bounded(-1.0, 1.0, shape=(2,)),
        ...                  SACConfig(hidden=[8]), prior=StandardNormalPrior(2))
        >>> prior_record(agent)["kind"]
        'standard'
    """
    from easrl.decoders.skill_prior import prior_fingerprint

    prior = getattr(agent, "prior", None)
    if prior is None:
        return None
    return {"kind": prior.kind, "config": prior.config(), "fingerprint": prior_fingerprint(prior)}


def save(run: RunParts, path: str | os.PathLike | None = None) -> Path:
    """Write ``run``'s checkpoint atomically (``checkpoint.pt`` in the run folder by default)."""
    return atomic_save(state_dict(run), path or checkpoint_path(run))


def load(run: RunParts, path: str | os.PathLike) -> None:
    """Restore into ``run`` everything :func:`state_dict` saved; count one more resume.

    Raises:
        CheckpointError: the file is corrupt, of another format, or was written with other
            settings (named, with how to resume with them).
    """
    ckpt = safe_load(path, expected_format="easrl.train")
    changed = config_differences(upgrade_config(ckpt.get("config") or {}), to_plain(run.cfg))
    if changed:
        raise CheckpointError(
            f"checkpoint {str(path)!r} does not fit this run's config: it was written "
            f"with other settings ({'; '.join(changed[:6])}"
            f"{f'; and {len(changed) - 6} more' if len(changed) > 6 else ''}). Resume "
            "with the settings it was written with (the values left of '->' as command-"
            "line overrides) or start a new run folder (resume=false overwrites this one)"
        )
    saved_decoder, current = ckpt.get("decoder") or {}, run.decoder_info or {}
    if (
        saved_decoder.get("fingerprint")
        and current.get("fingerprint")
        and saved_decoder["fingerprint"] != current["fingerprint"]
    ):
        raise CheckpointError(
            f"checkpoint {str(path)!r} was trained with the decoder "
            f"{saved_decoder.get('path') or saved_decoder.get('kind')!r}, but this run decodes "
            f"with {current.get('path') or current.get('kind')!r} (other weights or settings); "
            f"resume with action_space.decoder_path={saved_decoder.get('path')} or start a new "
            "run folder"
        )
    try:
        for k, m in run.agent.modules().items():
            m.load_state_dict(ckpt["modules"][k])
        for k, o in run.agent.optimizers.items():
            o.load_state_dict(ckpt["optimizers"][k])
        if run.replay is not None:
            her, sub_macro = run.relabel.her, run.relabel.sub_macro
            run.replay.load_state_dict(ckpt["buffer"])
            if her is not None and ckpt.get("her_rng") is not None:
                her.generator.set_state(ckpt["her_rng"])
            if sub_macro is not None and ckpt.get("sub_macro_rng") is not None:
                sub_macro.generator.set_state(ckpt["sub_macro_rng"])
    except (KeyError, RuntimeError, ValueError) as err:
        raise CheckpointError(
            f"checkpoint {str(path)!r} does not fit this run's config ({type(err).__name__}: "
            f"{err}); resume with the config it was written with (its 'config' entry) or "
            "start a new run folder"
        ) from err
    saved_prior, restored = ckpt.get("prior"), prior_record(run.agent)
    if saved_prior is not None and saved_prior != restored:
        raise CheckpointError(
            f"checkpoint {str(path)!r} was trained toward a {saved_prior['kind']} prior "
            f"{saved_prior['config']} but this run's restored prior is "
            f"{restored and restored['kind']} {restored and restored['config']}; resume with "
            "the config it was written with (its 'config' entry) or start a new run folder"
        )
    set_rng_state(ckpt["rng"])
    run.progress.load(ckpt["state"])
    run.progress.resumed = int(run.progress.resumed) + 1
    run.history = list(ckpt["history"])
    run.wandb_id = ckpt.get("wandb_id")


def resume(run: RunParts) -> None:
    """Continue from the checkpoint ``cfg.resume`` asks for, if any.

    ``resume``: a run folder or checkpoint file; ``None`` (the default) continues the run
    folder's own checkpoint when there is one; ``false`` starts over.
    """
    asked = run.cfg.resume
    if asked not in _NOT_RESUMING:
        load(run, checkpoint_path(str(asked)))
    elif asked is None and checkpoint_path(run).exists():
        load(run, checkpoint_path(run))


def resume_source(cfg: TrainConfig, run_dir: str | os.PathLike) -> Path | None:
    """The checkpoint a run of ``cfg`` in ``run_dir`` continues from (``None``: a fresh run).

    The same rule as :func:`resume`, before the run is built.

    Examples:
        >>> import tempfile
        >>> from easrl.config import TrainConfig
        >>> resume_source(TrainConfig(), tempfile.mkdtemp()) is None
        True
        >>> str(resume_source(TrainConfig(resume="runs/a/checkpoint.pt"), "."))
        'runs/a/checkpoint.pt'
    """
    asked = cfg.resume
    if asked not in _NOT_RESUMING:
        return checkpoint_path(str(asked))
    own = Path(run_dir) / CHECKPOINT_NAME
    return own if asked is None and own.exists() else None


def saved_decoder_path(cfg: TrainConfig, run_dir: str | os.PathLike) -> str | None:
    """The decoder file recorded by the checkpoint a resumed run continues from.

    ``None`` for a fresh run, a run without a learned decoder, or a recorded path that is
    not absolute or no longer a file. A resumed run loads this file instead of looking up
    the artifact cache under ``cfg.artifacts_dir`` (which, relative, depends on the working
    directory: from another one the cache misses and the decoder was fitted again);
    :func:`load` still checks its fingerprint against the checkpoint's.

    Examples:
        >>> import tempfile
        >>> from easrl.config import TrainConfig
        >>> saved_decoder_path(TrainConfig(), tempfile.mkdtemp()) is None
        True
    """
    if cfg.action_space.kind in ("primitive", *SIMPLE_DECODERS) or cfg.action_space.decoder_path:
        return None
    source = resume_source(cfg, run_dir)
    if source is None or not source.is_file():
        return None
    try:  # verified (and any error reported) when the run loads it
        ckpt = safe_load(source, expected_format="easrl.train", verify=False)
    except CheckpointError:
        return None
    path = (ckpt.get("decoder") or {}).get("path")
    if not path or not Path(path).is_absolute() or not Path(path).is_file():
        return None
    return str(path)


RUN_DECODER_NAME = "decoder.pt"
"""The run folder's own link (or copy) of its decoder file (:func:`keep_decoder_in_run`)."""


def keep_decoder_in_run(run_dir: str | os.PathLike, info: dict[str, Any]) -> Path | None:
    """Hard-link the decoder file ``info["path"]`` into the run folder (a copy across file
    systems), so the folder stays whole when ``artifacts/`` moves: :func:`restore_run`
    (``scripts/evaluate.py run=...``) falls back to it. An existing link is kept.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from easrl.decoders import RawChunkDecoder, save_decoder
        >>> src, run = Path(tempfile.mkdtemp()) / "d.pt", Path(tempfile.mkdtemp())
        >>> save_decoder(RawChunkDecoder(2, 3), src)
        >>> keep_decoder_in_run(run, {"path": str(src)}).name
        'decoder.pt'
        >>> keep_decoder_in_run(run, {"kind": "primitive"}) is None
        True
    """
    import shutil

    src = info.get("path")
    if not src or not Path(src).is_file():
        return None
    dst = Path(run_dir) / RUN_DECODER_NAME
    if dst.is_file() and os.path.samefile(src, dst):
        return dst
    tmp = dst.with_name(f".{RUN_DECODER_NAME}.{os.getpid()}.tmp")
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copy2(src, tmp)
    os.replace(tmp, dst)
    return dst


def restore_run(path: str | os.PathLike, run_dir: str | os.PathLike | None = None) -> RunParts:
    """Rebuild a run (its config, decoder and weights) from a checkpoint or run folder.

    The decoder is loaded from the path the checkpoint recorded (or built again for the
    non-learned baselines, :func:`~easrl.train.decoder_builder.make_decoder`). ``run_dir``: where
    the rebuilt run writes (the checkpoint's folder by default).
    """
    from easrl.config import config_from_dict

    path = checkpoint_path(path)
    ckpt = safe_load(path, expected_format="easrl.train")
    cfg = config_from_dict(ckpt["config"])
    cfg.resume = False
    info = ckpt.get("decoder") or {}
    learned = cfg.action_space.kind not in ("primitive", *SIMPLE_DECODERS)
    if learned and not info.get("path"):
        raise CheckpointError(f"checkpoint {str(path)!r} does not record its decoder path")
    decoder = None
    if cfg.action_space.kind != "primitive":
        saved_path = info.get("path") if learned else None
        if saved_path and not Path(saved_path).is_file():
            local = path.parent / RUN_DECODER_NAME  # artifacts/ moved: the run's own link
            if not local.is_file():
                raise CheckpointError(
                    f"the decoder {saved_path!r} that checkpoint {str(path)!r} was trained "
                    f"with is gone and the run folder holds no {RUN_DECODER_NAME}; put the "
                    "file back at that path (or a link to it)"
                )
            saved_path = str(local)
        low, high, action_dim = action_space_of(cfg)
        decoder, _ = make_decoder(cfg, low, high, action_dim, False, decoder_path=saved_path)
    run = make_run(cfg, run_dir or path.parent, decoder, info)
    load(run, path)
    return run
