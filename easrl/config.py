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


@dataclass
class PPOConfig:
    """PPO (ClipPPOLoss + GAE), the paper's choice. Lengths are in *policy* steps.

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


@dataclass
class SACConfig:
    """SAC (SACLoss, TD(0) target, soft target updates).

    ``frames_per_batch``, ``init_random_frames`` count *policy* steps; ``utd_ratio`` is
    gradient updates per *primitive env step* (so every action space gets the same compute
    per env step).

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
    alpha_init: float = 0.1
    target_entropy: str = "auto"
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    clip_targets: bool = False
    q_init: float | None = None
    critic_input: str = "auto"
    sub_macro_samples: int = 8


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

    Examples:
        >>> from easrl.config import ActionSpaceConfig
        >>> ActionSpaceConfig(name="raw_chunk", kind="raw_chunk", chunk_length=5).smdp
        True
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
        decoder: the decoder group (``conf/decoder``, helper C's keys; not schema-checked).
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


def validate(cfg: Any) -> None:
    """Checks Hydra's types cannot express; raises ``ValueError`` naming the fix."""
    kind = cfg.action_space.kind
    if kind not in ACTION_SPACE_KINDS:
        raise ValueError(
            f"action_space.kind={kind!r} is unknown; pick one of {', '.join(ACTION_SPACE_KINDS)}"
        )
    if cfg.action_space.reward_mode not in ("sum", "discounted"):
        raise ValueError(
            f"action_space.reward_mode={cfg.action_space.reward_mode!r}; use 'sum' or 'discounted'"
        )
    if cfg.algo.name not in ("ppo", "sac"):
        raise ValueError(f"algo.name={cfg.algo.name!r}; use algo=ppo or algo=sac")
    critic_input = getattr(cfg.algo, "critic_input", "auto")
    if cfg.algo.name == "sac" and critic_input not in CRITIC_INPUTS:
        raise ValueError(
            f"algo.critic_input={critic_input!r} is unknown; pick one of {', '.join(CRITIC_INPUTS)}"
        )
    if cfg.total_env_steps < 1:
        raise ValueError(f"total_env_steps must be >= 1, got {cfg.total_env_steps}")
    if cfg.logger.mode not in ("offline", "online", "disabled"):
        raise ValueError(f"logger.mode={cfg.logger.mode!r}; use offline, online or disabled")
    from easrl.envs import check_env_name, is_fetch

    check_env_name(cfg.env.name)
    check_env_name(cfg.env.demo_env)
    penalty = float(getattr(cfg.env, "time_penalty", 0.0) or 0.0)
    if penalty and is_fetch(cfg.env.name):
        raise ValueError(
            f"env.time_penalty={penalty} is a ContinuousWorld setting; {cfg.env.name} has its "
            "own reward (sparse -1/0 or dense); drop env.time_penalty"
        )
    if not math.isfinite(penalty) or penalty < 0:
        raise ValueError(f"env.time_penalty must be a finite number >= 0, got {penalty}")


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
