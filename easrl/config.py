"""Structured configs for training: typed dataclasses, registered in Hydra's ConfigStore.

The dataclasses are plain Python (no Hydra import at module import time): the library can
build them directly, and :func:`register_configs` (called by ``scripts/train.py``) stores
them as Hydra *schemas*, so a misspelt key or a wrongly typed value fails at start with
Hydra's own message (``Key 'lrr' not in 'SACConfig'``).

Schemas registered (at the top level, not in the groups, so ``--help`` lists only real
options; a group's YAML names its schema with ``- /schema_sac@_here_``):
    ``base_config`` (the whole run, :class:`TrainConfig`), ``schema_env``, ``schema_ppo``,
    ``schema_sac``, ``schema_action_space``, ``schema_logger``.

Examples:
    >>> from easrl.config import SACConfig, TrainConfig
    >>> cfg = TrainConfig(algo=SACConfig())
    >>> cfg.algo.name, cfg.env.name
    ('sac', 'FetchReach')
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any, Literal, get_args

# -- the allowed values of every string option, beside the fields that take them ----------
ActionSpaceKind = Literal[
    "latent",  # EASRL: the FAVAE decoder (decoder group)
    "primitive",  # plain RL on primitive actions, no transform
    "action_repeat",  # FiGAR-like: easrl.decoders.base.ActionRepeatDecoder
    "raw_chunk",  # fixed-length chunks of raw actions: easrl.decoders.base.RawChunkDecoder
    "segment_library",  # memorised demo segments (a baseline decoder)
    "vae",  # plain VAE over macro actions (a baseline decoder)
    "fixed_vae",  # fixed-length, SPiRL-style VAE (a baseline decoder)
]
RewardMode = Literal["discounted", "sum"]
PriorKind = Literal["none", "standard", "learned"]
KLSpace = Literal["box", "pre_tanh"]
CriticInput = Literal["auto", "latent", "latent+macro", "macro"]
UTDBasis = Literal["env_steps", "decisions", "transitions"]
AdamImplementation = Literal["default", "foreach", "fused"]
BCTarget = Literal["window", "steps"]
WandbMode = Literal["offline", "online", "disabled"]

ACTION_SPACE_KINDS: tuple[str, ...] = get_args(ActionSpaceKind)
LEARNED_KINDS = ("latent", "segment_library", "vae", "fixed_vae")
REWARD_MODES: tuple[str, ...] = get_args(RewardMode)
PRIOR_KINDS: tuple[str, ...] = get_args(PriorKind)
KL_SPACES: tuple[str, ...] = get_args(KLSpace)
CRITIC_INPUTS: tuple[str, ...] = get_args(CriticInput)
UTD_BASES: tuple[str, ...] = get_args(UTDBasis)
ADAM_IMPLEMENTATIONS: tuple[str, ...] = get_args(AdamImplementation)
BC_TARGETS: tuple[str, ...] = get_args(BCTarget)
"""What a latent policy's decoded macro is cloned toward (``algo.demos.bc_target``,
:mod:`easrl.agents.demo_bc`)."""
WANDB_MODES: tuple[str, ...] = get_args(WandbMode)


def choice(default: str, allowed: Any) -> Any:
    """A string field whose values are those of the ``Literal`` ``allowed``.

    OmegaConf types a field as ``str`` (it has no ``Literal``); the allowed values ride in
    the field's metadata and :func:`easrl.config_validation.check_choices` checks them all,
    in one place.

    Examples:
        >>> from dataclasses import dataclass, fields
        >>> @dataclass
        ... class Example:
        ...     kind: str = choice("box", KLSpace)
        >>> fields(Example)[0].metadata["choices"]
        ('box', 'pre_tanh')
    """
    return field(default=default, metadata={"choices": get_args(allowed)})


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
class PPOPriorConfig:
    """PPO's skill prior (``algo.prior``): a KL penalty toward ``p(z | s)`` over the latents.

    Examples:
        >>> PPOPriorConfig(kind="learned", coef=1e-3).kind
        'learned'
    """

    kind: str = choice("none", PriorKind)
    """``none`` (the ``entropy_coef`` bonus), ``standard`` (``N(0, I)``) or ``learned``
    (``p(z | s)`` fitted on the base-task demos, :mod:`easrl.decoders.prior`)."""
    coef: float = 0.01
    """With a prior: the weight of ``KL(pi || p)``, which replaces the entropy bonus."""


@dataclass
class PPOConfig:
    """PPO (ClipPPOLoss + GAE), the paper's choice. Lengths are in *policy* steps.

    Examples:
        >>> from easrl.config import PPOConfig
        >>> cfg = PPOConfig(epochs=4)
        >>> cfg.name, cfg.prior.kind
        ('ppo', 'none')
    """

    name: str = "ppo"
    """The algorithm (``algo=ppo``)."""
    lr: float = 3e-4
    """Adam's learning rate (actor and critic)."""
    gamma: float = 0.99
    """Discount per primitive step (a macro of ``k`` steps bootstraps with ``gamma**k``)."""
    lmbda: float = 0.95
    """GAE's lambda."""
    clip_epsilon: float = 0.2
    """The ratio clip of the surrogate objective."""
    entropy_coef: float = 1e-3
    """Weight of the entropy bonus (without a prior)."""
    critic_coef: float = 0.5
    """Weight of the value loss."""
    frames_per_batch: int = 512
    """Policy steps collected per update."""
    epochs: int = 4
    """Passes over each collected batch."""
    minibatch_size: int = 128
    """Policy steps per gradient step."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip."""
    hidden: list[int] = field(default_factory=lambda: [64, 64])
    """Hidden layer sizes of the actor and the critic."""
    normalize_advantage: bool = True
    """Normalise advantages per minibatch."""
    reward_scale: float = 1.0
    """Multiplies the rewards the critic and GAE see (not the logged returns): values of
    hundreds (ContinuousWorld at ``gamma = 0.999``) are learnt in smaller units."""
    prior: PPOPriorConfig = field(default_factory=PPOPriorConfig)
    """The skill prior (:class:`PPOPriorConfig`)."""


@dataclass
class SACScheduleConfig:
    """When and how SAC's gradient updates run (``algo.schedule``;
    :class:`easrl.agents.sac_schedule.SACUpdateSchedule`).

    Examples:
        >>> SACScheduleConfig(utd_basis="decisions", utd_ratio=2.0).actor_every
        1
    """

    init_random_frames: int = 50
    """Policy steps of uniform random actions before the first update (the warm-up)."""
    utd_ratio: float = 1.0
    """Gradient updates per unit of ``utd_basis``."""
    utd_basis: str = choice("env_steps", UTDBasis)
    """``env_steps`` (per primitive env step, the same compute per env step for every action
    space), ``decisions`` (per policy step: a macro action counts once) or ``transitions``
    (per transition written to the replay buffer, relabelled copies included)."""
    actor_every: int = 1
    """The actor and alpha step on every n-th update only, the critics on all (TD3's delayed
    policy updates; 1: plain SAC)."""
    optimizer: str = choice("default", AdamImplementation)
    """PyTorch's Adam implementation: ``default``, ``foreach`` or ``fused``."""


@dataclass
class SACCriticConfig:
    """What SAC's critics see and how their targets are formed (``algo.critic``).

    Examples:
        >>> SACCriticConfig(input="macro").sub_macro_samples
        8
    """

    input: str = choice("auto", CriticInput)
    """What the critics see of a latent action: ``latent`` (``z``), ``latent+macro`` (``z``
    plus its decoded macro's summed actions and relative length,
    :class:`~easrl.agents.networks.MacroFeatures`), ``macro`` (only the decoded macro) or
    ``auto`` (``macro`` where ``env.position_control``, else ``latent``)."""
    sub_macro_samples: int = 8
    """With ``input: macro``: pieces of each executed macro added as critic transitions
    (:mod:`easrl.agents.sub_macro`; 0: off)."""
    q_init: float | None = None
    """The critics' initial output (last layer's bias); ``null``: PyTorch's (near 0). At
    ``-1 / (1 - gamma)`` an untrained critic does not rank macros by length."""
    clip_targets: bool = False
    """Clip TD targets to the task's return range (Fetch, as the original HER code does)."""
    kl_in_target: bool = True
    """The TD target carries ``-alpha * KL`` (without a prior ``-alpha * log pi``), as SAC
    and SPiRL do; ``false`` bootstraps from ``min Q(s', a')`` alone."""


@dataclass
class SACPriorConfig:
    """SAC's skill prior and temperature (``algo.prior``; SPiRL's regulariser).

    With a prior, SAC's entropy term is ``-KL(pi || p)`` and alpha is tuned toward
    ``target_kl`` nats (``algo.target_entropy`` is then unused).

    Examples:
        >>> SACPriorConfig(kind="learned").kl_space
        'box'
    """

    kind: str = choice("none", PriorKind)
    """``none`` (plain SAC), ``standard`` (``N(0, I)``) or ``learned`` (``p(z | s)`` fitted
    on the base-task demos, :mod:`easrl.decoders.prior`)."""
    target_kl: float = 5.0
    """With a prior: alpha is tuned so that ``KL(pi || p)`` stays near this many nats."""
    kl_space: str = choice("box", KLSpace)
    """``box`` (one draw of ``log pi(z) - log p(z)`` over the squashed latent) or
    ``pre_tanh`` (closed-form KL of the pre-tanh Gaussians)."""
    min_std: float = 0.0
    """Floor of the prior's standard deviation (0: as fitted)."""
    obs_clip: float | None = None
    """Clip the observation a learned prior reads to this many demo stds (``null``: off)."""
    max_alpha: float | None = None
    """Cap on the temperature alpha (``null``: none)."""
    alpha_lr: float | None = None
    """The temperature's learning rate (``null``: ``algo.lr``)."""
    init_steps: int = 0
    """Before the first update, this many Adam steps fit the actor to the prior (SPiRL's
    start; 0: off)."""


@dataclass
class SACDemosConfig:
    """Demonstrations inside SAC's updates (``algo.demos``): demo replay and behaviour cloning.

    Examples:
        >>> SACDemosConfig(fraction=0.5, bc_weight=1.0).bc_q_filter
        True
    """

    fraction: float = 0.0
    """Share of every gradient batch drawn from the demos (:mod:`easrl.agents.demo_replay`;
    0: off)."""
    windows: int = 2
    """Demo windows cut per demo step (lengths from the decoder's segments)."""
    env: str | None = None
    """The task whose demos demo replay and the learned prior use (``null``:
    ``env.demo_env``, the decoder's)."""
    bc_weight: float = 0.0
    """Behaviour cloning on the demo rows of each batch, this weight in the actor's loss
    (:mod:`easrl.agents.demo_bc`, Nair et al. 2018; 0: off; needs ``fraction``)."""
    bc_q_filter: bool = True
    """Clone only where the critics score the demo's action above the policy's."""
    bc_target: str = choice("window", BCTarget)
    """What a latent policy's decoded macro is cloned toward: ``window`` (the demo window's
    macro features) or ``steps`` (the demo's own actions over the steps the macro runs)."""


@dataclass
class SACConfig:
    """SAC (SACLoss, TD(0) target, soft target updates); research switches in the groups.

    ``frames_per_batch`` counts *policy* steps. The groups: :class:`SACScheduleConfig`
    (``algo.schedule``), :class:`SACCriticConfig` (``algo.critic``), :class:`SACPriorConfig`
    (``algo.prior``), :class:`SACDemosConfig` (``algo.demos``).

    Examples:
        >>> from easrl.config import SACConfig, SACCriticConfig
        >>> cfg = SACConfig(critic=SACCriticConfig(q_init=-20.0))
        >>> cfg.name, cfg.critic.input, cfg.critic.q_init
        ('sac', 'auto', -20.0)
    """

    name: str = "sac"
    """The algorithm (``algo=sac``)."""
    lr: float = 1e-3
    """Adam's learning rate (actor, critics and, unless ``prior.alpha_lr``, alpha)."""
    gamma: float = 0.95
    """Discount per primitive step (a macro of ``k`` steps bootstraps with ``gamma**k``)."""
    tau: float = 0.05
    """Soft target update rate."""
    batch_size: int = 256
    """Transitions per gradient update."""
    buffer_size: int = 100_000
    """Replay buffer capacity (transitions)."""
    memmap_buffer: bool = False
    """Keep the replay buffer in memory-mapped files under the run folder."""
    frames_per_batch: int = 8
    """Policy steps collected between updates."""
    alpha_init: float = 0.1
    """The temperature's initial value."""
    target_entropy: str = "auto"
    """``auto`` (``-dim`` scaled to the action box) or a number."""
    hidden: list[int] = field(default_factory=lambda: [256, 256])
    """Hidden layer sizes of the actor and the critics."""
    schedule: SACScheduleConfig = field(default_factory=SACScheduleConfig)
    """When and how updates run (:class:`SACScheduleConfig`)."""
    critic: SACCriticConfig = field(default_factory=SACCriticConfig)
    """What the critics see (:class:`SACCriticConfig`)."""
    prior: SACPriorConfig = field(default_factory=SACPriorConfig)
    """The skill prior (:class:`SACPriorConfig`)."""
    demos: SACDemosConfig = field(default_factory=SACDemosConfig)
    """Demo replay and behaviour cloning (:class:`SACDemosConfig`)."""


AlgoConfig = SACConfig | PPOConfig
"""The algorithm configs ``algo`` takes (the algo group picks one)."""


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
