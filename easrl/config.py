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

from dataclasses import asdict, dataclass, field, is_dataclass
from typing import Any

# Action-space kinds and whether they need a learned decoder (built by easrl.decoders.build).
ACTION_SPACE_KINDS = (
    "latent",  # EASRL: the FAVAE decoder (decoder group)
    "primitive",  # plain RL on primitive actions, no transform
    "action_repeat",  # FiGAR-like: easrl.decoders.base.ActionRepeatDecoder
    "raw_chunk",  # fixed-length chunks of raw actions: easrl.decoders.base.RawChunkDecoder
    "segment_library",  # memorised demo segments (a baseline decoder)
    "vae",  # plain VAE over macro actions (a baseline decoder)
    "fixed_vae",  # fixed-length, SPiRL-style VAE (a baseline decoder)
)
LEARNED_KINDS = ("latent", "segment_library", "vae", "fixed_vae")

BC_TARGETS = ("window", "steps")
"""What a latent policy's decoded macro is cloned toward (``algo.bc_target``,
:mod:`easrl.agents.demo_bc`)."""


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

    ``reward_scale`` multiplies the rewards the critic and GAE see (not the logged
    returns): ContinuousWorld's ``-|p - g|`` per step with a ``+200`` bonus gives values of
    hundreds at ``gamma = 0.999``, which an unscaled critic under one global gradient-norm
    clip fits too slowly for the advantages to carry the bonus (docs/wallgap.md).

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
    reward_scale: float = 1.0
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
    (TD3's delayed policy updates; 1: plain SAC). A critic-only update is cheaper when the
    critic reads macro features: no decode of fresh latents with a backward pass
    (docs/throughput.md measures it).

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
    ``demo_windows`` windows per demo step (:mod:`easrl.agents.demo_replay`; 0: off).
    ``demo_env`` names the task whose demos the agent uses, for demo replay and the learned
    prior alike (``None``: ``env.demo_env``'s, the decoder's own). ``bc_weight`` adds
    behaviour cloning on the demo rows of each batch to the actor's loss, times that weight
    (:mod:`easrl.agents.demo_bc`, Nair et al. 2018; 0: off; needs ``demo_fraction``), kept
    only where the critics prefer the demo's action when ``bc_q_filter``. ``bc_target`` is
    what a latent policy's decoded macro is cloned toward: ``"window"`` (the demo window's
    macro features) or ``"steps"`` (the demo's own actions over the steps the macro runs).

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
    demo_env: str | None = None
    bc_weight: float = 0.0
    bc_q_filter: bool = True
    bc_target: str = "window"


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
    # outside the groups, so that --help does not list them as options of a group; a
    # group's YAML takes its schema with ``- /schema_<name>@_here_``
    cs.store(name="schema_env", node=EnvConfig)
    cs.store(name="schema_ppo", node=PPOConfig)
    cs.store(name="schema_sac", node=SACConfig)
    cs.store(name="schema_action_space", node=ActionSpaceConfig)
    cs.store(name="schema_logger", node=LoggerConfig)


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
