"""The algorithm configs: a core of what SAC's and PPO's papers name, research switches nested.

``algo=sac`` is :class:`SACConfig` with its groups ``schedule`` (:class:`SACScheduleConfig`),
``critic`` (:class:`SACCriticConfig`), ``prior`` (:class:`SACPriorConfig`) and ``demos``
(:class:`SACDemosConfig`); ``algo=ppo`` is :class:`PPOConfig` with ``prior``
(:class:`PPOPriorConfig`). Every field has its own docstring. Importable from
:mod:`easrl.config` too.

Examples:
    >>> cfg = SACConfig(prior=SACPriorConfig(kind="learned"))
    >>> cfg.prior.kind, cfg.demos.fraction, PPOConfig().prior.coef
    ('learned', 0.0, 0.01)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from easrl.config_choices import (
    AdamImplementation,
    BCTarget,
    CriticInput,
    KLSpace,
    PriorKind,
    UTDBasis,
    choice,
)


@dataclass
class PPOPriorConfig:
    """PPO's skill prior (``algo.prior``): a KL penalty toward ``p(z | s)`` over the latents.

    Examples:
        >>> PPOPriorConfig(kind="learned", coef=1e-3).kind
        'learned'
    """

    kind: str = choice("none", PriorKind)
    """``none`` (the ``entropy_coef`` bonus), ``standard`` (``N(0, I)``) or ``learned``
    (``p(z | s)`` fitted on the base-task demos, :mod:`easrl.decoders.skill_prior`)."""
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
    decode_horizon: int | None = None
    """Decode only this many steps of a latent the critics score (fresh actor latents, the
    TD target's next latents, behaviour cloning's) where its macro has stopped within them
    (soft probability of still running below 1e-6), the whole ``L_max`` of the others: the
    same features, fewer steps computed (FAVAE decoders;
    :meth:`~easrl.decoders.favae.FAVAEDecoder.decode_with_mask`).
    ``null``: always the whole sequence."""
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
    on the base-task demos, :mod:`easrl.decoders.skill_prior`)."""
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
    bc_fused: bool = False
    """Behaviour cloning reads the actor loss's own policy pass (and, for ``steps`` with
    critics reading precomputed macro features, its decode: one decoder call for the sampled
    and the demo rows' deterministic latents) instead of running its own. The same loss up to
    float rounding, fewer calls (``conf/algo/sac.yaml`` turns it on; ``False`` here so that
    runs recorded before it resume as they ran; docs/throughput.md)."""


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
