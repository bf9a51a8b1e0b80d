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

from easrl.config import (
    LEARNED_KINDS,
    ActionSpaceConfig,
    EnvConfig,
    LoggerConfig,
    PPOConfig,
    SACConfig,
    TrainConfig,
    to_plain,
)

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
    hidden = list(algo.hidden)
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
        if algo.prior.kind != "none":
            _check_range(algo.prior, "coef", 0.0, None, "algo.prior.")
    else:
        _check_range(algo, "tau", 0.0, 1.0, w, low_open=True)
        _check_range(algo, "batch_size", 1, None, w, integer=True)
        _check_range(algo, "buffer_size", 1, None, w, integer=True)
        _check_range(algo, "alpha_init", 0.0, None, w, low_open=True)
        _check_sac_groups(algo)
        target = algo.target_entropy
        if target != "auto":
            try:
                ok = math.isfinite(float(target))
            except (TypeError, ValueError):
                ok = False
            if not ok:
                _fail(f"algo.target_entropy={target!r} must be 'auto' or a number (e.g. -4)")


def _check_sac_groups(algo: SACConfig) -> None:
    """Ranges and combinations inside SAC's ``schedule``, ``critic``, ``prior``, ``demos``."""
    schedule, critic, prior, demos = algo.schedule, algo.critic, algo.prior, algo.demos
    _check_range(schedule, "init_random_frames", 0, None, "algo.schedule.", integer=True)
    _check_range(schedule, "utd_ratio", 0.0, None, "algo.schedule.", low_open=True)
    _check_range(schedule, "actor_every", 1, None, "algo.schedule.", integer=True)
    _check_range(critic, "sub_macro_samples", 0, None, "algo.critic.", integer=True)
    if critic.decode_horizon is not None:
        _check_range(
            critic,
            "decode_horizon",
            1,
            None,
            "algo.critic.",
            integer=True,
            hint=" (decoded steps; null: all of them)",
        )
    if critic.q_init is not None:
        _check_range(critic, "q_init", None, None, "algo.critic.")
    _check_range(prior, "init_steps", 0, None, "algo.prior.", integer=True)
    if int(prior.init_steps) and prior.kind == "none":
        _fail(
            f"algo.prior.init_steps={prior.init_steps} fits the policy to a skill prior but "
            "algo.prior.kind=none; set algo.prior.kind=standard or learned, or "
            "algo.prior.init_steps=0"
        )
    if prior.kind != "none":
        _check_range(prior, "target_kl", 0.0, None, "algo.prior.", low_open=True, hint=" (nats)")
        _check_range(prior, "min_std", 0.0, None, "algo.prior.")
        if prior.obs_clip is not None:
            _check_range(prior, "obs_clip", 0.0, None, "algo.prior.", low_open=True,
                         hint=" (demo stds) or null")  # fmt: skip
    for key in ("max_alpha", "alpha_lr"):
        if getattr(prior, key) is not None:
            _check_range(prior, key, 0.0, None, "algo.prior.", low_open=True, hint=" (or null)")
    fraction = _number(demos, "fraction", "algo.demos.")
    if not 0.0 <= fraction < 1.0:
        _fail(
            f"algo.demos.fraction={fraction} must be >= 0 and < 1 (the share of each "
            "gradient batch drawn from the demos; 0: off)"
        )
    _check_range(demos, "windows", 1, None, "algo.demos.", integer=True)
    bc_weight = _number(demos, "bc_weight", "algo.demos.")
    if bc_weight < 0.0:
        _fail(f"algo.demos.bc_weight={bc_weight} must be >= 0 (0: no behaviour cloning)")
    if bc_weight and not fraction:
        _fail(
            f"algo.demos.bc_weight={bc_weight} clones the demo rows of each batch and there are "
            "none: set algo.demos.fraction > 0 (e.g. 0.5), or algo.demos.bc_weight=0"
        )


def check_choices(node: Any, schema: type, where: str) -> None:
    """Every string option of ``node`` (a config or its OmegaConf form, of the dataclass
    ``schema``) holds one of its allowed values (:func:`easrl.config.choice`), nested groups
    included: the one place the allowed values are checked.

    Examples:
        >>> from easrl.config import SACConfig, SACPriorConfig
        >>> check_choices(SACConfig(), SACConfig, "algo")
        >>> try:
        ...     check_choices(SACConfig(prior=SACPriorConfig(kind="lerned")), SACConfig, "algo")
        ... except ValueError as err:
        ...     print(err)
        algo.prior.kind='lerned' is unknown; pick one of none, standard, learned
    """
    import dataclasses
    import typing

    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        value = getattr(node, f.name)
        allowed = f.metadata.get("choices")
        if allowed is not None and value not in allowed:
            _fail(f"{where}.{f.name}={value!r} is unknown; pick one of {', '.join(allowed)}")
        if dataclasses.is_dataclass(hints[f.name]):
            check_choices(value, hints[f.name], f"{where}.{f.name}")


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
    physics = dict(env.physics)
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


def validate(cfg: TrainConfig) -> None:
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
    if cfg.algo is None or cfg.algo.name not in ("ppo", "sac"):
        _fail(f"algo.name={cfg.algo and cfg.algo.name!r}; use algo=ppo or algo=sac")
    check_choices(cfg.env, EnvConfig, "env")
    check_choices(cfg.algo, SACConfig if cfg.algo.name == "sac" else PPOConfig, "algo")
    check_choices(cfg.action_space, ActionSpaceConfig, "action_space")
    check_choices(cfg.logger, LoggerConfig, "logger")
    kind = cfg.action_space.kind
    _check_algo(cfg.algo)
    _check_range(cfg, "total_env_steps", 1, None, integer=True)
    _check_range(cfg, "eval_every", 0, None, integer=True, hint=" (0: only at the end)")
    _check_range(cfg, "checkpoint_every", 0, None, integer=True, hint=" (0: only at the end)")
    _check_range(cfg, "eval_episodes", 1, None, integer=True)
    _check_range(cfg, "seed", 0, SEED_LIMIT - 1, integer=True)
    _check_range(cfg.demos, "seed", 0, SEED_LIMIT - 1, "demos.", integer=True)
    _check_range(cfg.demos, "n_episodes", 1, None, "demos.", integer=True)
    _check_range(cfg, "threads", 1, None, integer=True, hint=" (torch threads)")
    _check_device(str(cfg.device))
    _check_range(cfg, "her_k", 0, None, integer=True)
    _check_range(cfg.env, "max_episode_steps", 1, None, "env.", integer=True)
    _check_range(cfg.env, "num_envs", 1, None, "env.", integer=True)
    _check_range(cfg.env, "num_workers", 1, None, "env.", integer=True)
    if int(cfg.env.num_envs) % int(cfg.env.num_workers):
        _fail(
            f"env.num_envs={cfg.env.num_envs} worlds cannot be split evenly over "
            f"env.num_workers={cfg.env.num_workers} worker processes; make env.num_envs a "
            "multiple of env.num_workers"
        )
    _check_range(cfg.logger, "log_every", 1, None, "logger.", integer=True)
    from easrl.envs import check_env_name, is_goal_conditioned

    check_env_name(cfg.env.name)
    check_env_name(cfg.env.demo_env)
    if cfg.her and cfg.algo.name != "sac":
        _fail(
            f"her=true needs algo=sac: hindsight relabelling rewrites SAC's replay buffer and "
            f"{cfg.algo.name} has none; drop her=true or use algo=sac"
        )
    if cfg.her and not is_goal_conditioned(cfg.env.name):
        _fail(
            f"her=true needs a goal-conditioned Fetch or PointMaze env, not {cfg.env.name}; "
            "drop her=true"
        )
    penalty = float(cfg.env.time_penalty)
    if penalty and is_goal_conditioned(cfg.env.name):
        _fail(
            f"env.time_penalty={penalty} is a ContinuousWorld setting; {cfg.env.name} has its "
            "own reward (sparse or dense); drop env.time_penalty"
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
    prior = cfg.algo.prior.kind
    if cfg.algo.name == "sac":
        fraction = float(cfg.algo.demos.fraction)
        if fraction and not is_goal_conditioned(cfg.env.name):
            _fail(f"algo.demos.fraction: {cfg.env.name} is not a Fetch task; set it to 0")
        if fraction and kind != "primitive":  # (demo_builders.py would refuse it after the decoder)
            from easrl.train.choices import RunChoices

            choices = RunChoices.resolve(cfg)
            if choices.critic_input != "macro" or not choices.sub_macro_samples:
                _fail(
                    "algo.demos.fraction replays demo action sequences, which have no latent: "
                    "the critics must read macro features only; set algo.critic.input=macro "
                    "and algo.critic.sub_macro_samples > 0, or algo.demos.fraction=0"
                )
        demo_env = cfg.algo.demos.env
        if demo_env is not None and not is_goal_conditioned(demo_env) and fraction:
            _fail(f"algo.demos.env={demo_env} is not a Fetch task; demo replay needs one, or null")
    if prior != "none" and kind == "primitive":
        _fail(
            f"algo.prior.kind={prior} is a prior over a decoder's latents and "
            "action_space=primitive has none; use algo.prior.kind=none"
        )
    if prior == "learned" and kind not in ("latent", "vae") and not space.decoder_path:
        _fail(
            f"algo.prior.kind=learned needs a decoder that encodes demo segments "
            f"(action_space=latent or vae), not action_space.kind={kind}; use "
            "algo.prior.kind=standard"
        )
