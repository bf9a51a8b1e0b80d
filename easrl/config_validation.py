"""Checks of a training config that Hydra's types cannot express, before any expensive work.

:func:`validate` checks a whole run's config (ranges, combinations, the decoder group, the
artifacts folder); :func:`validate_decoder_config` a decoder group alone. Both raise a
one-line :class:`~easrl.errors.ConfigError` that names the key and the fix.

Examples:
    >>> from easrl.config import SACConfig, TrainConfig
    >>> from easrl.config_validation import validate
    >>> try:
    ...     validate(TrainConfig(algo=SACConfig(batch_size=0)))
    ... except ValueError as err:
    ...     print(err)
    algo.batch_size=0 must be >= 1
"""

from __future__ import annotations

import math
from typing import Any

from easrl.config import ACTION_SPACE_KINDS, BC_TARGETS, LEARNED_KINDS, to_plain

CRITIC_INPUTS = ("auto", "latent", "latent+macro", "macro")

SEED_LIMIT = 2**32
"""Seeds must lie in ``[0, SEED_LIMIT)`` (numpy's range)."""


def _fail(msg: str) -> None:
    from easrl.errors import ConfigError

    raise ConfigError(msg)


def _number(cfg: Any, key: str, where: str = "") -> float:
    """``cfg.<key>`` as a float; a one-line error if it is not a number."""
    value = getattr(cfg, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        _fail(f"{where}{key}={value!r} must be a number (e.g. {where}{key}=0.5)")
    return float(value)


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


def _check_range(
    cfg: Any,
    key: str,
    low: float | None = None,
    high: float | None = None,
    where: str = "",
    low_open: bool = False,
    integer: bool = False,
    hint: str = "",
) -> None:
    """``low <= cfg.<key> <= high`` (``low < ...`` with ``low_open``), finite."""
    value = _number(cfg, key, where)
    name = f"{where}{key}"
    if integer and not float(value).is_integer():
        _fail(f"{name}={getattr(cfg, key)!r} must be a whole number")
    bad = not math.isfinite(value)
    bad |= low is not None and (value <= low if low_open else value < low)
    bad |= high is not None and value > high
    if bad:
        lo = "" if low is None else f"{'>' if low_open else '>='} {_fmt(low)}"
        hi = "" if high is None else f"<= {_fmt(high)}"
        span = " and ".join(x for x in (lo, hi) if x) or "finite"
        _fail(f"{name}={getattr(cfg, key)!r} must be {span}{hint}")


def _check_algo(algo: Any) -> None:
    w = "algo."
    _check_range(algo, "gamma", 0.0, 1.0, w, low_open=True, hint=" (a discount, e.g. 0.99)")
    _check_range(algo, "lr", 0.0, None, w, low_open=True, hint=" (e.g. algo.lr=3e-4)")
    _check_range(algo, "frames_per_batch", 1, None, w, integer=True)
    hidden = list(getattr(algo, "hidden", []) or [])
    if not hidden or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in hidden):
        _fail(f"algo.hidden={hidden!r} must be a non-empty list of layer sizes >= 1")
    if algo.name == "ppo":
        _check_range(algo, "lmbda", 0.0, 1.0, w)
        _check_range(algo, "clip_epsilon", 0.0, None, w, low_open=True)
        _check_range(algo, "entropy_coef", 0.0, None, w)
        _check_range(algo, "critic_coef", 0.0, None, w)
        _check_range(algo, "epochs", 1, None, w, integer=True)
        _check_range(algo, "minibatch_size", 1, None, w, integer=True)
        _check_range(algo, "max_grad_norm", 0.0, None, w, low_open=True)
        _check_range(algo, "reward_scale", 0.0, None, w, low_open=True, hint=" (e.g. 0.01)")
    else:
        _check_range(algo, "tau", 0.0, 1.0, w, low_open=True)
        _check_range(algo, "batch_size", 1, None, w, integer=True)
        _check_range(algo, "buffer_size", 1, None, w, integer=True)
        _check_range(algo, "init_random_frames", 0, None, w, integer=True)
        _check_range(algo, "utd_ratio", 0.0, None, w, low_open=True)
        _check_range(algo, "actor_every", 1, None, w, integer=True)
        _check_range(algo, "prior_init_steps", 0, None, w, integer=True)
        if int(getattr(algo, "prior_init_steps", 0) or 0) and getattr(algo, "prior", "none") in (
            None,
            "none",
        ):
            _fail(
                f"algo.prior_init_steps={algo.prior_init_steps} fits the policy to a skill prior "
                "but algo.prior=none; set algo.prior=standard or learned, or prior_init_steps=0"
            )
        _check_range(algo, "alpha_init", 0.0, None, w, low_open=True)
        _check_range(algo, "sub_macro_samples", 0, None, w, integer=True)
        if getattr(algo, "q_init", None) is not None:
            _check_range(algo, "q_init", None, None, w)
        target = algo.target_entropy
        if target != "auto":
            try:
                ok = math.isfinite(float(target))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                _fail(f"algo.target_entropy={target!r} must be 'auto' or a number (e.g. -4)")


def _type_name(hint: Any) -> str:
    import types
    import typing

    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in args)
    if hint is type(None):
        return "null"
    if typing.get_origin(hint) in (list, tuple):
        return f"a list of {_type_name(args[0])}" if args else "a list"
    return getattr(hint, "__name__", str(hint))


def _matches(value: Any, hint: Any) -> bool:
    """Whether a plain config value fits a dataclass field's type hint."""
    import types
    import typing

    if hint is Any:
        return True
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return any(_matches(value, a) for a in args)
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    if origin in (list, tuple):
        return isinstance(value, list | tuple) and all(_matches(v, args[0]) for v in value)
    return True  # a type this checker does not know: the builder checks it


def _check_physics(env: Any) -> None:
    """``env.physics``: ContinuousWorld fields only, each known and in range."""
    physics = dict(getattr(env, "physics", None) or {})
    if not physics:
        return
    if not str(env.name).startswith("ContinuousWorld-"):
        _fail(
            f"env.physics={physics} sets ContinuousWorld physics, and {env.name} is not a "
            "ContinuousWorld env; drop env.physics"
        )
    from easrl.envs.continuous_world import ContinuousWorldPhysics

    try:
        ContinuousWorldPhysics.from_kwargs(**physics)
    except TypeError as err:  # an unknown field, named with the valid ones
        _fail(f"env.physics: {err}")
    except ValueError as err:  # a value out of range, named with its bounds
        _fail(f"env.{err}")


def _check_fields(values: Any, hints: dict[str, Any], where: str) -> None:
    if not isinstance(values, dict):
        _fail(f"{where} must be a group of settings, got {values!r}")
    unknown = sorted(set(values) - set(hints))
    if unknown:
        _fail(
            f"{where}.{unknown[0]} is not a setting; known: {', '.join(sorted(hints))} "
            "(check the spelling)"
        )
    for key, value in values.items():
        if not _matches(value, hints[key]):
            _fail(
                f"{where}.{key}={value!r} must be {_type_name(hints[key])} "
                f"(see conf/decoder/*.yaml for an example)"
            )


def validate_decoder_config(decoder: Any, where: str = "decoder") -> None:
    """Type and range checks of a decoder group (``conf/decoder/*.yaml``), before any fit.

    Raises:
        ConfigError: an unknown key, a wrongly typed or out-of-range value, naming it.

    Examples:
        >>> validate_decoder_config({"kind": "favae", "model": {"lr": 1e-3}})
        >>> try:
        ...     validate_decoder_config({"kind": "favae", "model": {"lr": "abc"}})
        ... except ValueError as err:
        ...     print(err)
        decoder.model.lr='abc' must be float (see conf/decoder/*.yaml for an example)
    """
    import typing

    from easrl.decoders.build import DECODER_KINDS, build_decoder_from_demos
    from easrl.decoders.favae import FAVAEConfig
    from easrl.demos.segmentation import SegmentationConfig

    decoder = to_plain(decoder) if not isinstance(decoder, dict) else dict(decoder)
    kind = decoder.get("kind", "favae")
    if kind not in DECODER_KINDS:
        _fail(f"{where}.kind={kind!r} is unknown; pick one of {', '.join(DECODER_KINDS)}")
    hints = typing.get_type_hints(build_decoder_from_demos)
    own = {"episodes", "action_low", "action_high", "true_phases", "progress", "log_fn"}
    top = {k: v for k, v in hints.items() if k not in own | {"return", "segmentation", "model"}}
    top.update(kind=str, segmentation=dict, model=dict)
    unknown = sorted(set(decoder) - set(top))
    if unknown:
        _fail(f"{where}.{unknown[0]} is not a decoder setting; known: {', '.join(sorted(top))}")
    for key in ("max_length", "window", "stride", "max_segments"):
        value = decoder.get(key)
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            _fail(f"{where}.{key}={value!r} must be a whole number >= 1 (or null where allowed)")
    fraction = decoder.get("val_fraction", 0.1)
    if not _matches(fraction, float) or not 0.0 <= float(fraction) < 1.0:
        _fail(f"{where}.val_fraction={fraction!r} must be a number in [0, 1)")
    for key, cls in (("model", FAVAEConfig), ("segmentation", SegmentationConfig)):
        values = decoder.get(key) or {}
        _check_fields(values, typing.get_type_hints(cls), f"{where}.{key}")
        try:
            cls.from_dict(dict(values))
        except (TypeError, ValueError) as err:
            _fail(f"{where}.{key}: {str(err).splitlines()[0]}")


def _check_device(device: str) -> None:
    """``device`` names a torch device this machine has (a one-line error otherwise)."""
    import torch

    try:
        kind = torch.device(device).type
    except RuntimeError:
        _fail(f"device={device!r} is not a torch device; use device=cpu or device=cuda")
    if kind == "cuda" and not torch.cuda.is_available():
        _fail(f"device={device!r} but torch finds no CUDA GPU on this machine; use device=cpu")
    if kind not in ("cpu", "cuda"):
        _fail(f"device={device!r}: easrl trains on cpu or cuda; use device=cpu or device=cuda")


def validate(cfg: Any) -> None:
    """Checks Hydra's types cannot express, before any expensive work.

    Ranges (``algo.gamma`` in ``(0, 1]``, counts ``>= 1``, seeds in ``[0, 2**32)``...),
    combinations (``her=true`` needs SAC on a Fetch task), the decoder group's types, and
    that the artifacts folder can be written when a decoder is to be built.

    Raises:
        ConfigError: (a ``ValueError``) one line naming the key and the fix.
        UnknownEnvError: an env name easrl does not know.
        NotWritableError: the artifacts folder cannot be written.

    Examples:
        >>> from easrl.config import ActionSpaceConfig, SACConfig, TrainConfig
        >>> from easrl.config_validation import validate
        >>> validate(TrainConfig(algo=SACConfig(), action_space=ActionSpaceConfig(
        ...     name="primitive", kind="primitive")))
        >>> try:
        ...     validate(TrainConfig(algo=SACConfig(gamma=1.5)))
        ... except ValueError as err:
        ...     print(err)
        algo.gamma=1.5 must be > 0 and <= 1 (a discount, e.g. 0.99)
    """
    kind = cfg.action_space.kind
    if kind not in ACTION_SPACE_KINDS:
        _fail(f"action_space.kind={kind!r} is unknown; pick one of {', '.join(ACTION_SPACE_KINDS)}")
    if cfg.action_space.reward_mode not in ("sum", "discounted"):
        _fail(
            f"action_space.reward_mode={cfg.action_space.reward_mode!r}; use 'sum' or 'discounted'"
        )
    if cfg.algo is None or getattr(cfg.algo, "name", None) not in ("ppo", "sac"):
        _fail(f"algo.name={getattr(cfg.algo, 'name', None)!r}; use algo=ppo or algo=sac")
    critic_input = getattr(cfg.algo, "critic_input", "auto")
    if cfg.algo.name == "sac" and critic_input not in CRITIC_INPUTS:
        _fail(
            f"algo.critic_input={critic_input!r} is unknown; pick one of {', '.join(CRITIC_INPUTS)}"
        )
    _check_algo(cfg.algo)
    _check_range(cfg, "total_env_steps", 1, None, integer=True)
    _check_range(cfg, "eval_every", 0, None, integer=True, hint=" (0: only at the end)")
    _check_range(cfg, "checkpoint_every", 0, None, integer=True, hint=" (0: only at the end)")
    _check_range(cfg, "eval_episodes", 1, None, integer=True)
    _check_range(cfg, "seed", 0, SEED_LIMIT - 1, integer=True)
    _check_range(cfg.demos, "seed", 0, SEED_LIMIT - 1, "demos.", integer=True)
    _check_range(cfg.demos, "n_episodes", 1, None, "demos.", integer=True)
    _check_range(cfg, "threads", 1, None, integer=True, hint=" (torch threads)")
    _check_device(str(getattr(cfg, "device", "cpu")))
    _check_range(cfg, "her_k", 0, None, integer=True)
    _check_range(cfg.env, "max_episode_steps", 1, None, "env.", integer=True)
    _check_range(cfg.env, "num_envs", 1, None, "env.", integer=True)
    _check_range(cfg.logger, "log_every", 1, None, "logger.", integer=True)
    if cfg.logger.mode not in ("offline", "online", "disabled"):
        _fail(f"logger.mode={cfg.logger.mode!r}; use offline, online or disabled")
    from easrl.envs import check_env_name, is_fetch

    check_env_name(cfg.env.name)
    check_env_name(cfg.env.demo_env)
    if cfg.her and cfg.algo.name != "sac":
        _fail(
            f"her=true needs algo=sac: hindsight relabelling rewrites SAC's replay buffer and "
            f"{cfg.algo.name} has none; drop her=true or use algo=sac"
        )
    if cfg.her and not is_fetch(cfg.env.name):
        _fail(f"her=true needs a goal-conditioned Fetch env, not {cfg.env.name}; drop her=true")
    penalty = float(getattr(cfg.env, "time_penalty", 0.0) or 0.0)
    if penalty and is_fetch(cfg.env.name):
        _fail(
            f"env.time_penalty={penalty} is a ContinuousWorld setting; {cfg.env.name} has its "
            "own reward (sparse -1/0 or dense); drop env.time_penalty"
        )
    if not math.isfinite(penalty) or penalty < 0:
        _fail(f"env.time_penalty must be a finite number >= 0, got {penalty}")
    _check_physics(cfg.env)
    space = cfg.action_space
    _check_range(space, "latent_low", None, None, "action_space.")
    _check_range(space, "latent_high", None, None, "action_space.")
    if not float(space.latent_low) < float(space.latent_high):
        _fail(
            f"action_space.latent_low={space.latent_low} must be < latent_high={space.latent_high}"
        )
    _check_range(space, "chunk_length", 1, None, "action_space.", integer=True)
    _check_range(space, "max_repeat", 1, None, "action_space.", integer=True)
    _check_range(space, "min_macro_length", 1, None, "action_space.", integer=True)
    if space.kind == "primitive" and int(space.min_macro_length) != 1:
        _fail(
            f"action_space.min_macro_length={space.min_macro_length} floors decoded macro "
            "actions and action_space=primitive has none; set action_space.min_macro_length=1 "
            "(a preset's SAC+HER baseline, e.g. experiment=fetch_pick_and_place_her, does)"
        )
    if space.decoder_path:
        from pathlib import Path

        if not Path(str(space.decoder_path)).is_file():
            _fail(
                f"action_space.decoder_path={str(space.decoder_path)!r} is not a file; pass a "
                "decoder checkpoint (scripts/fit_decoder.py writes one) or drop the option"
            )
    elif kind in LEARNED_KINDS:
        validate_decoder_config(cfg.decoder)
        from easrl.checkpoint import check_writable_dir

        check_writable_dir(cfg.artifacts_dir, "artifacts folder (artifacts_dir)", create=False)
    # algo.prior: a prior over a decoder's latents (a learned one needs an encoder)
    prior = getattr(cfg.algo, "prior", "none")
    if prior not in ("none", "standard", "learned"):
        _fail(f"algo.prior={prior!r} is unknown; pick one of none, standard, learned")
    if prior != "none" and cfg.algo.name == "sac":
        _check_range(cfg.algo, "target_kl", 0.0, None, "algo.", low_open=True, hint=" (nats)")
        kl_space = getattr(cfg.algo, "kl_space", "box")
        if kl_space not in ("box", "pre_tanh"):
            _fail(f"algo.kl_space={kl_space!r} is unknown; pick one of box, pre_tanh")
        _check_range(cfg.algo, "prior_min_std", 0.0, None, "algo.")
        if getattr(cfg.algo, "prior_obs_clip", None) is not None:
            _check_range(cfg.algo, "prior_obs_clip", 0.0, None, "algo.", low_open=True,
                         hint=" (demo stds) or null")  # fmt: skip
    if cfg.algo.name == "sac":
        for key in ("max_alpha", "alpha_lr"):
            if getattr(cfg.algo, key, None) is not None:
                _check_range(cfg.algo, key, 0.0, None, "algo.", low_open=True, hint=" (or null)")
    if cfg.algo.name == "sac":
        fraction = float(getattr(cfg.algo, "demo_fraction", 0.0) or 0.0)
        if not 0.0 <= fraction < 1.0:
            _fail(
                f"algo.demo_fraction={fraction} must be >= 0 and < 1 (the share of each "
                "gradient batch drawn from the demos; 0: off)"
            )
        _check_range(cfg.algo, "demo_windows", 1, None, "algo.", integer=True)
        bc_weight = float(getattr(cfg.algo, "bc_weight", 0.0) or 0.0)
        if bc_weight < 0.0:
            _fail(f"algo.bc_weight={bc_weight} must be >= 0 (0: no behaviour cloning)")
        bc_target = getattr(cfg.algo, "bc_target", "window")
        if bc_target not in BC_TARGETS:
            _fail(f"algo.bc_target={bc_target} is not one of {', '.join(BC_TARGETS)}")
        if bc_weight and not fraction:
            _fail(
                f"algo.bc_weight={bc_weight} clones the demo rows of each batch and there are "
                "none: set algo.demo_fraction > 0 (e.g. 0.5), or algo.bc_weight=0"
            )
        if fraction and not is_fetch(cfg.env.name):
            _fail(f"algo.demo_fraction: {cfg.env.name} is not a Fetch task; set it to 0")
        demo_env = getattr(cfg.algo, "demo_env", None)
        if demo_env is not None and not is_fetch(demo_env) and fraction:
            _fail(f"algo.demo_env={demo_env} is not a Fetch task; demo replay needs one, or null")
    if prior != "none" and cfg.algo.name == "ppo":
        _check_range(cfg.algo, "prior_coef", 0.0, None, "algo.")
    if prior != "none" and kind == "primitive":
        _fail(
            f"algo.prior={prior} is a prior over a decoder's latents and action_space=primitive "
            "has none; use algo.prior=none"
        )
    if prior == "learned" and kind not in ("latent", "vae") and not space.decoder_path:
        _fail(
            f"algo.prior=learned needs a decoder that encodes demo segments (action_space=latent "
            f"or vae), not action_space.kind={kind}; use algo.prior=standard"
        )
