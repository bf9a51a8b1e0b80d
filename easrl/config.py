"""Structured configs for training: typed dataclasses, registered in Hydra's ConfigStore.

The dataclasses are plain Python (no Hydra import at module import time): the library can
build them directly, and :func:`register_configs` (called by ``scripts/train.py``) stores
them as Hydra *schemas*, so a misspelt key or a wrongly typed value fails at start with
Hydra's own message (``Key 'lrr' not in 'SACConfig'``).

Schemas registered (at the top level, not in the groups, so ``--help`` lists only real
options; a group's YAML names its schema with ``- /schema_sac@_here_``):
    ``base_config`` (the whole run, :class:`TrainConfig`), ``schema_env``, ``schema_ppo``,
    ``schema_sac``, ``schema_action_space``, ``schema_logger``, ``schema_segmentation``
    (:class:`~easrl.demos.segmentation.SegmentationConfig`, the decoder's segmentation block).

Examples:
    >>> from easrl.config import SACConfig, TrainConfig
    >>> cfg = TrainConfig(algo=SACConfig())
    >>> cfg.algo.name, cfg.env.name
    ('sac', 'FetchReach')
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any

from easrl.algo_config import (  # noqa: F401  (importable from easrl.config)
    AlgoConfig,
    PPOConfig,
    PPOPriorConfig,
    SACConfig,
    SACCriticConfig,
    SACDemosConfig,
    SACPriorConfig,
    SACScheduleConfig,
)
from easrl.config_choices import (  # noqa: F401  (importable from easrl.config)
    ACTION_SPACE_KINDS,
    ADAM_IMPLEMENTATIONS,
    BC_TARGETS,
    CRITIC_INPUTS,
    KL_SPACES,
    LEARNED_KINDS,
    PRIOR_KINDS,
    REWARD_MODES,
    UTD_BASES,
    WANDB_MODES,
    ActionSpaceKind,
    AdamImplementation,
    BCTarget,
    CriticInput,
    KLSpace,
    PriorKind,
    RewardMode,
    UTDBasis,
    WandbMode,
    choice,
)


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
        num_workers: worker processes that step the ``num_envs`` worlds (a TorchRL
            ``ParallelEnv``, each worker with its share of the worlds and its own copy of
            the latent transform; 1: all in the training process). ``num_envs`` must be a
            multiple of it.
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
    num_workers: int = 1
    position_control: bool | None = None
    physics: dict[str, float] = field(default_factory=dict)
    level: int | None = None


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
            (``conf/algo/sac.yaml`` reads ``algo.schedule.utd_basis`` and
            ``algo.schedule.utd_ratio`` from these unless they are set).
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
    kind: str = choice("latent", ActionSpaceKind)
    latent_low: float = -3.0
    latent_high: float = 3.0
    reward_mode: str = choice("discounted", RewardMode)
    smdp: bool = True
    chunk_length: int = 4
    max_repeat: int = 8
    decoder_path: str | None = None
    utd_basis: str = choice("env_steps", UTDBasis)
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
    mode: str = choice("offline", WandbMode)  # wandb mode: offline | online | disabled
    project: str = "easrl"
    tensorboard: bool = False
    log_every: int = 1  # log training metrics every N collector batches


@dataclass
class TrainConfig:
    """The whole run (``conf/config.yaml``).

    Budgets count *primitive* env steps, whatever one policy step executes.

    Attributes:
        seed: seeds torch, numpy, random and the envs.
        total_env_steps: primitive env steps to train for. The collector batch that
            crosses it is cut after the decision (one per env) that reaches it: exact for
            primitive actions on one env, else past it by less than ``num_envs`` macro
            actions (the rest of that batch is collected but dropped, not learnt from).
        eval_every: primitive env steps between evaluations (0: only at the end).
        eval_episodes: deterministic, seeded evaluation episodes.
        checkpoint_every: primitive env steps between checkpoints (0: only at the end).
        resume: a run folder or checkpoint file to continue; ``None`` resumes the current
            run folder if it holds a checkpoint (``resume=false`` in YAML disables that).
        decoder: the decoder group (``conf/decoder``; checked by
            :func:`~easrl.config_validation.validate`, not by the schema).
        demos: the demonstrations the decoder is fitted on.
        her: hindsight relabelling (``None``: on for goal-conditioned envs).
        her_k: relabelled copies per transition (the "future" strategy).
        artifacts_dir: cache for demos, segmentations and decoders.
        device: torch device.
        progress: tqdm progress bars; without them, one status line per evaluation
            (:class:`easrl.train.status_line.StatusLine`).
        threads: torch threads (``torch.set_num_threads``).

    Examples:
        >>> from easrl.config import SACConfig, TrainConfig
        >>> cfg = TrainConfig(algo=SACConfig(), total_env_steps=4000)
        >>> cfg.algo.name, cfg.total_env_steps, cfg.action_space.name
        ('sac', 4000, 'latent')
    """

    env: EnvConfig = field(default_factory=EnvConfig)
    algo: AlgoConfig = field(default_factory=SACConfig)
    action_space: ActionSpaceConfig = field(default_factory=ActionSpaceConfig)
    decoder: dict[str, object] = field(default_factory=dict)
    demos: DemosConfig = field(default_factory=DemosConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    seed: int = 0
    total_env_steps: int = 4000
    eval_every: int = 1000
    eval_episodes: int = 20
    checkpoint_every: int = 1000
    resume: str | bool | None = None
    her: bool | None = None
    her_k: int = 4
    artifacts_dir: str = "artifacts"
    device: str = "cpu"
    progress: bool = True
    threads: int = 1
    plot: bool = True


OPEN_IN_SCHEMA = ("algo", "decoder")
""":class:`TrainConfig` fields the Hydra schema leaves open: OmegaConf has no union of
structured configs, so the algo group's YAML types ``algo`` with its own schema
(``schema_sac`` or ``schema_ppo``), and the decoder groups differ by kind (checked by
:func:`easrl.config_validation.validate_decoder_config`)."""


def hydra_schema() -> type:
    """:class:`TrainConfig` as OmegaConf can store it: :data:`OPEN_IN_SCHEMA` left untyped.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> OmegaConf.structured(hydra_schema()).algo is None
        True
    """
    import typing
    from dataclasses import MISSING, make_dataclass
    from typing import Any as Open  # OmegaConf's untyped node

    hints = typing.get_type_hints(TrainConfig)
    spec: list[tuple[str, object, object]] = []
    for f in fields(TrainConfig):
        if f.name in OPEN_IN_SCHEMA:
            spec.append((f.name, Open, field(default=None)))
        elif f.default is not MISSING:
            spec.append((f.name, hints[f.name], field(default=f.default)))
        else:
            spec.append((f.name, hints[f.name], field(default_factory=f.default_factory)))
    return make_dataclass("TrainConfigSchema", spec)


def register_configs() -> None:
    """Store the schemas in Hydra's ConfigStore (call before ``@hydra.main`` runs)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=hydra_schema())
    # outside the groups, so that --help does not list them as options of a group; a
    # group's YAML takes its schema with ``- /schema_<name>@_here_``
    cs.store(name="schema_env", node=EnvConfig)
    cs.store(name="schema_ppo", node=PPOConfig)
    cs.store(name="schema_sac", node=SACConfig)
    cs.store(name="schema_action_space", node=ActionSpaceConfig)
    cs.store(name="schema_logger", node=LoggerConfig)
    from easrl.demos.segmentation import SegmentationConfig

    # the decoder group's segmentation block: its heuristics take their defaults from here
    cs.store(name="schema_segmentation", node=SegmentationConfig)


# -- configs written before the algorithm groups were nested -------------------------------
FLAT_SAC_KEYS = {
    "init_random_frames": ("schedule", "init_random_frames"),
    "utd_ratio": ("schedule", "utd_ratio"),
    "utd_basis": ("schedule", "utd_basis"),
    "actor_every": ("schedule", "actor_every"),
    "optimizer": ("schedule", "optimizer"),
    "critic_input": ("critic", "input"),
    "sub_macro_samples": ("critic", "sub_macro_samples"),
    "q_init": ("critic", "q_init"),
    "clip_targets": ("critic", "clip_targets"),
    "kl_in_target": ("critic", "kl_in_target"),
    "prior": ("prior", "kind"),
    "target_kl": ("prior", "target_kl"),
    "kl_space": ("prior", "kl_space"),
    "prior_min_std": ("prior", "min_std"),
    "prior_obs_clip": ("prior", "obs_clip"),
    "max_alpha": ("prior", "max_alpha"),
    "alpha_lr": ("prior", "alpha_lr"),
    "prior_init_steps": ("prior", "init_steps"),
    "demo_fraction": ("demos", "fraction"),
    "demo_windows": ("demos", "windows"),
    "demo_env": ("demos", "env"),
    "bc_weight": ("demos", "bc_weight"),
    "bc_q_filter": ("demos", "bc_q_filter"),
    "bc_target": ("demos", "bc_target"),
}
"""``algo.<old key>`` of a SAC config written before the groups: ``(group, key)`` now."""
FLAT_PPO_KEYS = {"prior": ("prior", "kind"), "prior_coef": ("prior", "coef")}
"""``algo.<old key>`` of a PPO config written before the groups: ``(group, key)`` now."""


def flat_algo_keys(algo_name: str) -> dict[str, tuple[str, str]]:
    """The old flat ``algo`` keys of ``algo_name`` and where each lives now."""
    return FLAT_PPO_KEYS if algo_name == "ppo" else FLAT_SAC_KEYS


def upgrade_config(d: dict[str, Any]) -> dict[str, Any]:
    """A plain config (a checkpoint's or a run's) in today's layout; the input is not changed.

    The one place that knows older layouts: the flat algorithm keys of configs written
    before the ``algo`` groups (``algo.prior.kind: learned`` is ``algo.prior.kind: learned``,
    :data:`FLAT_SAC_KEYS`, :data:`FLAT_PPO_KEYS`). Keys a config does not have take their
    defaults when it is built (:func:`config_from_dict`).

    Examples:
        >>> old = {"algo": {"name": "sac", "prior": "learned", "demo_fraction": 0.5}}
        >>> upgrade_config(old)["algo"]
        {'name': 'sac', 'prior': {'kind': 'learned'}, 'demos': {'fraction': 0.5}}
        >>> upgrade_config(upgrade_config(old)) == upgrade_config(old)
        True
    """
    out = copy.deepcopy(dict(d))
    algo = out.get("algo")
    if not isinstance(algo, dict):
        return out
    moves = flat_algo_keys(str(algo.get("name", "sac")))
    upgraded: dict[str, Any] = {}
    for key, value in algo.items():
        if key in moves and not (key == "prior" and isinstance(value, dict)):
            group, name = moves[key]
            upgraded.setdefault(group, {})[name] = value
        elif isinstance(value, dict) and isinstance(upgraded.get(key), dict):
            upgraded[key] = {**value, **upgraded[key]}
        else:
            upgraded[key] = value
    out["algo"] = upgraded
    return out


def _build(cls: type, values: dict[str, Any]) -> Any:
    """``cls(**values)`` with its nested dataclass fields built from their dicts."""
    import typing

    hints = typing.get_type_hints(cls)
    kwargs = {}
    for f in fields(cls):
        if f.name not in values:
            continue
        value, hint = values[f.name], hints[f.name]
        if is_dataclass(hint) and isinstance(value, dict):
            value = _build(hint, value)
        kwargs[f.name] = value
    unknown = sorted(set(values) - {f.name for f in fields(cls)})
    if unknown:
        raise TypeError(f"{cls.__name__} has no setting {unknown[0]!r}")
    return cls(**kwargs)


def config_from_dict(d: dict[str, Any]) -> TrainConfig:
    """Rebuild a :class:`TrainConfig` from its plain form (a checkpoint's ``config`` entry),
    upgraded to today's layout first (:func:`upgrade_config`).

    Examples:
        >>> from dataclasses import asdict
        >>> cfg = config_from_dict(asdict(TrainConfig(algo=PPOConfig())))
        >>> type(cfg.algo).__name__
        'PPOConfig'
        >>> config_from_dict({"algo": {"name": "sac", "prior": "standard"}}).algo.prior.kind
        'standard'
    """
    d = upgrade_config(d)
    algo = dict(d.pop("algo", None) or {"name": "sac"})
    algo_cls = PPOConfig if algo.get("name") == "ppo" else SACConfig
    cfg = _build(TrainConfig, d)
    cfg.algo = _build(algo_cls, algo)
    return cfg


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


def _unused(saved: Any, current: Any, name: str) -> bool:
    """Whether the group ``name`` is switched off on both sides, so its other settings do not
    act (``algo.prior`` with ``kind: none``: a preset that changes its weight does not change
    a run without a prior)."""
    if name != "algo.prior" or not (isinstance(saved, dict) and isinstance(current, dict)):
        return False
    return saved.get("kind") == current.get("kind") == "none"


def config_differences(saved: Any, current: Any, prefix: str = "") -> list[str]:
    """``"key: saved -> current"`` for every leaf that differs (keys only one side has,
    e.g. options added to the code later, are not differences), except
    :data:`RESUMABLE_KEYS` and the settings of a prior both sides have switched off.

    Examples:
        >>> config_differences({"seed": 1, "algo": {"lr": 0.1}, "total_env_steps": 5},
        ...                    {"seed": 1, "algo": {"lr": 0.2}, "total_env_steps": 9})
        ['algo.lr: 0.1 -> 0.2']
        >>> config_differences({"algo": {"prior": {"kind": "none", "coef": 0.01}}},
        ...                    {"algo": {"prior": {"kind": "none", "coef": 0.001}}})
        []
    """
    out: list[str] = []
    for key in saved.keys() & current.keys():
        name = f"{prefix}{key}"
        if name in RESUMABLE_KEYS or _unused(saved[key], current[key], name):
            continue
        a, b = saved[key], current[key]
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_differences(a, b, f"{name}.")
        elif a != b:
            out.append(f"{name}: {a!r} -> {b!r}")
    return sorted(out)


def to_plain(cfg: Any) -> dict[str, Any]:
    """A config (dataclass or OmegaConf) as plain dicts/lists (for JSON and checkpoints).

    Examples:
        >>> to_plain(TrainConfig())["algo"]["prior"]["kind"]
        'none'
    """
    if is_dataclass(cfg):
        return asdict(cfg)
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    except (ImportError, ValueError):
        return dict(cfg)
