"""Structured configs for training: typed dataclasses, registered in Hydra's ConfigStore.

The dataclasses are plain Python (no Hydra import at module import time): the library can
build them directly, and :func:`register_configs` (called by ``scripts/train.py``) stores
them as Hydra *schemas*, so a misspelt key or a wrongly typed value fails at start with
Hydra's own message (``Key 'lrr' not in 'SACConfig'``).

Schemas registered:
    ``base_config`` (the whole run, :class:`TrainConfig`), ``env/base_env``,
    ``algo/base_ppo``, ``algo/base_sac``, ``action_space/base_action_space``,
    ``logger/base_logger``.

Examples:
    >>> from easrl.config import SACConfig, TrainConfig
    >>> cfg = TrainConfig(algo=SACConfig())
    >>> cfg.algo.name, cfg.env.name
    ('sac', 'FetchReach')
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, is_dataclass
from typing import Any

# Action-space kinds and whether they need a learned decoder (built by easrl.decoders.build).
ACTION_SPACE_KINDS = (
    "latent",  # EASRL: the FAVAE decoder (decoder group)
    "primitive",  # plain RL on primitive actions, no transform
    "action_repeat",  # FiGAR-like: easrl.decoders.base.ActionRepeatDecoder
    "raw_chunk",  # fixed-length chunks of raw actions: easrl.decoders.base.RawChunkDecoder
    "segment_library",  # memorised demo segments (C's baseline decoders)
    "vae",  # plain VAE over macro actions (C)
    "fixed_vae",  # fixed-length, SPiRL-style VAE (C)
)
LEARNED_KINDS = ("latent", "segment_library", "vae", "fixed_vae")


@dataclass
class EnvConfig:
    """One environment (``conf/env/<name>.yaml``).

    Attributes:
        name: an easrl env name (see :data:`easrl.envs.ENV_NAMES`).
        max_episode_steps: episode limit in primitive steps.
        sparse: sparse reward (Fetch: -1/0; ContinuousWorld: no per-step distance term).
        time_penalty: ContinuousWorld only: a constant cost ``c >= 0`` per primitive step
            (reward ``-c`` on top of the rest; 0: off).
        goal_conditioned: observations carry ``achieved_goal`` / ``desired_goal``.
        demo_env: the base task whose expert demonstrations train the decoder.
        num_envs: worlds per collector (ContinuousWorld batches them; Fetch: SerialEnv).
        position_control: actions command displacements (Fetch's mocap), so a macro
            action's summed actions say where it goes; SAC's ``critic_input: auto`` then
            scores latents by their decoded macro action. ``None``: true for Fetch tasks.
        physics: ContinuousWorld only: fields of
            :class:`~easrl.envs.continuous_world.ContinuousWorldPhysics` to change (for
            example ``{goal_fraction: 0.5}``, a goal halfway to the corner).
        level: the rung of a difficulty ladder this setting is (``conf/env/
            ContinuousWorld-Ladder*.yaml``): a label for logs and results, no effect on the env.

    Examples:
        >>> from easrl.config import EnvConfig
        >>> EnvConfig(name="FetchPush").max_episode_steps
        50
    """

    name: str = "FetchReach"
    max_episode_steps: int = 50
    sparse: bool = True
    time_penalty: float = 0.0
    goal_conditioned: bool = True
    demo_env: str = "FetchPickAndPlace"
    num_envs: int = 1
    position_control: bool | None = None
    physics: dict[str, float] = field(default_factory=dict)
    level: int | None = None


@dataclass
class PPOConfig:
    """PPO (ClipPPOLoss + GAE), the paper's choice. Lengths are in *policy* steps.

    ``prior`` regularises a latent policy toward a skill prior over the decoder's latents
    (:mod:`easrl.decoders.prior`): ``"none"`` (the ``entropy_coef`` bonus), ``"standard"``
    (``N(0, I)``) or ``"learned"`` (``p(z | s)`` fitted on the base-task demos); with one,
    the entropy bonus is replaced by the penalty ``prior_coef * KL(pi || p)``.

    Examples:
        >>> from easrl.config import PPOConfig
        >>> PPOConfig(epochs=4).name
        'ppo'
    """

    name: str = "ppo"
    lr: float = 3e-4
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coef: float = 1e-3
    critic_coef: float = 0.5
    frames_per_batch: int = 512
    epochs: int = 4
    minibatch_size: int = 128
    max_grad_norm: float = 0.5
    hidden: list[int] = field(default_factory=lambda: [64, 64])
    normalize_advantage: bool = True
    prior: str = "none"
    prior_coef: float = 0.01


@dataclass
class SACConfig:
    """SAC (SACLoss, TD(0) target, soft target updates).

    ``frames_per_batch``, ``init_random_frames`` count *policy* steps. ``utd_ratio`` is
    gradient updates per unit of ``utd_basis``: ``"env_steps"`` (per primitive env step, the
    same compute per env step for every action space), ``"decisions"`` (per policy step: one
    macro action counts once, however many env steps it ran) or ``"transitions"`` (per
    transition written to the replay buffer, hindsight copies and sub-macro pieces included).

    ``actor_every`` delays the policy: the actor and alpha take a gradient step on every
    ``actor_every``-th update only, the critics (and their soft targets) on all of them
    (TD3's delayed policy updates; 1: plain SAC). A critic-only update costs about 45% of a
    full one when the critic reads macro features (no decode of fresh latents with a
    backward pass).

    ``optimizer`` picks PyTorch's Adam implementation: ``"default"`` (PyTorch's choice),
    ``"foreach"`` or ``"fused"`` (one kernel over all parameters; fastest on CPU).

    ``clip_targets`` clips TD targets to the task's return range (Fetch, as the original
    HER code does; off by default).

    ``target_entropy`` ``"auto"`` is ``-dim`` scaled to the action box
    (:func:`easrl.agents.sac.box_target_entropy`; ``-dim`` for ``[-1, 1]``), or a number.

    ``q_init`` sets the critics' initial output (their last layer's bias); ``None`` keeps
    PyTorch's initialisation (outputs near 0). With a sparse -1/0 reward, 0 is optimistic:
    a macro action's own reward counts its length in full while the bootstrap adds almost
    nothing, so an untrained critic ranks macros by length. At ``-1 / (1 - gamma)`` (the
    value of never reaching the goal; -20 for gamma 0.95) the first targets score every
    macro length alike. An ablation, off in the presets (docs/results.md, experiment 6).

    ``critic_input`` is what the critics see of an action with a decoder: ``"latent"``
    (``z``), ``"latent+macro"`` (``z`` plus its decoded macro action's summed actions and
    relative length, :class:`~easrl.agents.networks.MacroFeatures`), ``"macro"`` (only the
    decoded macro action) or ``"auto"`` (``"macro"`` where ``env.position_control``, else
    ``"latent"``). With ``"macro"``, ``sub_macro_samples`` pieces of each executed macro
    action are added as critic transitions (:mod:`easrl.agents.sub_macro`; 0 turns it off).

    ``prior`` keeps a latent policy near a skill prior over the decoder's latents
    (:mod:`easrl.decoders.prior`, SPiRL's regulariser): ``"none"`` (plain SAC),
    ``"standard"`` (``N(0, I)``, the decoder's own prior) or ``"learned"`` (``p(z | s)``
    fitted on the base-task demos). With one, SAC's entropy term is ``-KL(pi || p)`` and
    alpha is tuned toward ``target_kl`` nats (``target_entropy`` is then unused).
    ``kl_space`` says how that divergence is measured (:data:`easrl.agents.prior.KL_SPACES`):
    ``"box"`` (one draw of ``log pi(z) - log p(z)`` over the squashed latent, tanh Jacobian
    included) or ``"pre_tanh"`` (closed-form KL of the policy's pre-tanh Gaussian against
    the prior in pre-tanh units). ``prior_min_std`` floors the prior's standard deviation
    (0: as fitted); ``prior_obs_clip`` clips the observation a learned prior reads to that
    many demo standard deviations (``None``: off; off the demos its MLP extrapolates);
    ``max_alpha`` caps alpha (``None``: no cap); ``alpha_lr`` is alpha's learning rate
    (``None``: ``lr``). ``prior_init_steps`` starts the policy at the prior, as SPiRL does:
    before the first gradient update, that many Adam steps fit the actor to the prior
    (closed-form KL over replayed warm-up states; 0: off). ``kl_in_target`` keeps the
    ``-alpha * KL`` (without a prior: ``-alpha * log pi``) term in the TD target, as SAC and
    SPiRL do; ``False`` bootstraps from ``min Q(s', a')`` alone, so the divergence only
    regularises the policy (BRAC's "policy regularisation" form) and the critics learn the
    task's return whatever alpha is. ``demo_fraction`` fills that share of every batch with
    ``demo_windows`` demo windows per demo step (:mod:`easrl.agents.demo_replay`; 0: off).

    Examples:
        >>> from easrl.config import SACConfig
        >>> cfg = SACConfig(q_init=-20.0)
        >>> cfg.name, cfg.critic_input, cfg.q_init
        ('sac', 'auto', -20.0)
    """

    name: str = "sac"
    lr: float = 1e-3
    gamma: float = 0.95
    tau: float = 0.05
    batch_size: int = 256
    buffer_size: int = 100_000
    memmap_buffer: bool = False
    init_random_frames: int = 50
    frames_per_batch: int = 8
    utd_ratio: float = 1.0
    utd_basis: str = "env_steps"
    actor_every: int = 1
    optimizer: str = "default"
    alpha_init: float = 0.1
    target_entropy: str = "auto"
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    clip_targets: bool = False
    q_init: float | None = None
    critic_input: str = "auto"
    sub_macro_samples: int = 8
    prior: str = "none"
    target_kl: float = 5.0
    kl_space: str = "box"
    prior_min_std: float = 0.0
    prior_obs_clip: float | None = None
    max_alpha: float | None = None
    alpha_lr: float | None = None
    prior_init_steps: int = 0
    kl_in_target: bool = True
    demo_fraction: float = 0.0
    demo_windows: int = 2


@dataclass
class ActionSpaceConfig:
    """What one policy step means (``conf/action_space/*.yaml``).

    Attributes:
        name: a label for logs (usually the file name).
        kind: one of :data:`ACTION_SPACE_KINDS`.
        latent_low, latent_high: the latent box the policy acts in (learned decoders).
        reward_mode: ``"discounted"`` (semi-MDP: ``sum_j gamma**j r_j``) or ``"sum"``.
        smdp: bootstrap with ``gamma**k`` (k = executed chunk length); ``False`` falls
            back to a constant ``gamma`` per policy step.
        chunk_length: ``raw_chunk``: the fixed chunk length.
        max_repeat: ``action_repeat``: the longest repetition.
        decoder_path: use this decoder checkpoint instead of building one.
        utd_basis, utd_ratio: the SAC update schedule this action space asks for
            (``conf/algo/sac.yaml`` reads ``algo.utd_basis`` and ``algo.utd_ratio`` from
            these unless they are set): 1 update per env step for primitive actions, 2 per
            decision (per macro action) for the learned latent space.
        min_macro_length: execute at least this many decoded steps per decision (default
            1: the decoder's own length); the critic's macro features see the same floor
            (:attr:`easrl.decoders.base.ActionSequenceDecoder.min_length`).

    Examples:
        >>> from easrl.config import ActionSpaceConfig
        >>> ActionSpaceConfig(name="raw_chunk", kind="raw_chunk", chunk_length=5).smdp
        True
        >>> ActionSpaceConfig().utd_basis, ActionSpaceConfig().utd_ratio
        ('env_steps', 1.0)
    """

    name: str = "latent"
    kind: str = "latent"
    latent_low: float = -3.0
    latent_high: float = 3.0
    reward_mode: str = "discounted"
    smdp: bool = True
    chunk_length: int = 4
    max_repeat: int = 8
    decoder_path: str | None = None
    utd_basis: str = "env_steps"
    utd_ratio: float = 1.0
    min_macro_length: int = 1


@dataclass
class DemosConfig:
    """The base-task demonstrations a learned decoder is fitted on (``env.demo_env``'s expert).

    Examples:
        >>> from easrl.config import DemosConfig
        >>> DemosConfig(n_episodes=20).n_episodes
        20
    """

    n_episodes: int = 100
    seed: int = 0


@dataclass
class LoggerConfig:
    """Loggers (torchrl.record.loggers): CSV always, plus wandb and/or TensorBoard.

    Examples:
        >>> from easrl.config import LoggerConfig
        >>> LoggerConfig(wandb=False, tensorboard=True).wandb
        False
    """

    wandb: bool = True
    mode: str = "offline"  # wandb mode: offline | online | disabled
    project: str = "easrl"
    tensorboard: bool = False
    log_every: int = 1  # log training metrics every N collector batches


@dataclass
class TrainConfig:
    """The whole run (``conf/config.yaml``).

    Budgets count *primitive* env steps, whatever one policy step executes.

    Attributes:
        seed: seeds torch, numpy, random and the envs.
        total_env_steps: primitive env steps to train for.
        eval_every: primitive env steps between evaluations (0: only at the end).
        eval_episodes: deterministic, seeded evaluation episodes.
        checkpoint_every: primitive env steps between checkpoints (0: only at the end).
        resume: a run folder or checkpoint file to continue; ``None`` resumes the current
            run folder if it holds a checkpoint (``resume=false`` in YAML disables that).
        decoder: the decoder group (``conf/decoder``; :func:`validate` checks it, not the schema).
        demos: the demonstrations the decoder is fitted on.
        her: hindsight relabelling (``None``: on for goal-conditioned envs).
        her_k: relabelled copies per transition (the "future" strategy).
        artifacts_dir: cache for demos, segmentations and decoders.
        device: torch device.
        progress: tqdm progress bars.
        threads: torch threads (``torch.set_num_threads``).

    Examples:
        >>> from easrl.config import SACConfig, TrainConfig
        >>> cfg = TrainConfig(algo=SACConfig(), total_env_steps=4000)
        >>> cfg.algo.name, cfg.total_env_steps, cfg.action_space.name
        ('sac', 4000, 'latent')
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    algo: Any = None  # SACConfig or PPOConfig (the algo group picks the schema)
    action_space: ActionSpaceConfig = field(default_factory=ActionSpaceConfig)
    decoder: Any = field(default_factory=dict)
    demos: DemosConfig = field(default_factory=DemosConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    seed: int = 0
    total_env_steps: int = 4000
    eval_every: int = 1000
    eval_episodes: int = 20
    checkpoint_every: int = 1000
    resume: Any = None
    her: bool | None = None
    her_k: int = 4
    artifacts_dir: str = "artifacts"
    device: str = "cpu"
    progress: bool = True
    threads: int = 1
    plot: bool = True


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore (call before ``@hydra.main`` runs)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=TrainConfig)
    cs.store(group="env", name="base_env", node=EnvConfig)
    cs.store(group="algo", name="base_ppo", node=PPOConfig)
    cs.store(group="algo", name="base_sac", node=SACConfig)
    cs.store(group="action_space", name="base_action_space", node=ActionSpaceConfig)
    cs.store(group="logger", name="base_logger", node=LoggerConfig)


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
        >>> from easrl.config import SACConfig, TrainConfig, validate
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
        if fraction and not is_fetch(cfg.env.name):
            _fail(f"algo.demo_fraction: {cfg.env.name} is not a Fetch task; set it to 0")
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


def config_from_dict(d: dict[str, Any]) -> TrainConfig:
    """Rebuild a :class:`TrainConfig` from its plain form (a checkpoint's ``config`` entry).

    Examples:
        >>> from dataclasses import asdict
        >>> cfg = config_from_dict(asdict(TrainConfig(algo=PPOConfig())))
        >>> type(cfg.algo).__name__
        'PPOConfig'
    """
    d = dict(d)
    algo = dict(d.pop("algo") or {"name": "sac"})
    algo_cls = PPOConfig if algo.get("name") == "ppo" else SACConfig
    return TrainConfig(
        env=EnvConfig(**d.pop("env")),
        algo=algo_cls(**algo),
        action_space=ActionSpaceConfig(**d.pop("action_space")),
        logger=LoggerConfig(**d.pop("logger")),
        demos=DemosConfig(**d.pop("demos", {})),
        **d,
    )


RESUMABLE_KEYS = (
    "total_env_steps",
    "eval_every",
    "eval_episodes",
    "checkpoint_every",
    "resume",
    "progress",
    "plot",
    "threads",
    "device",
    "artifacts_dir",
    "logger",
)
"""Config keys (and groups) a resumed run may change: how long and how it is watched, not
what is trained. Any other difference from the checkpoint's config refuses the resume."""


def config_differences(saved: Any, current: Any, prefix: str = "") -> list[str]:
    """``"key: saved -> current"`` for every leaf that differs (keys only one side has,
    e.g. options added to the code later, are not differences), except
    :data:`RESUMABLE_KEYS`.

    Examples:
        >>> config_differences({"seed": 1, "algo": {"lr": 0.1}, "total_env_steps": 5},
        ...                    {"seed": 1, "algo": {"lr": 0.2}, "total_env_steps": 9})
        ['algo.lr: 0.1 -> 0.2']
    """
    out: list[str] = []
    for key in saved.keys() & current.keys():
        name = f"{prefix}{key}"
        if name in RESUMABLE_KEYS:
            continue
        a, b = saved[key], current[key]
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_differences(a, b, f"{name}.")
        elif a != b:
            out.append(f"{name}: {a!r} -> {b!r}")
    return sorted(out)


def to_plain(cfg: Any) -> dict[str, Any]:
    """A config (dataclass or OmegaConf) as plain dicts/lists (for JSON and checkpoints)."""
    if is_dataclass(cfg):
        return asdict(cfg)
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except (ImportError, ValueError):
        return dict(cfg)
