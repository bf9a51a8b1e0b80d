"""What a run's config resolves to: :class:`RunChoices`, computed once, frozen.

The builders (:mod:`easrl.train.builders`) read these choices instead of re-deriving them
from the config: which algorithm, whether the task is a Fetch task, whether HER is on, what
SAC's critics see, the TD-target bounds, the prior, whose demos the agent uses.

Examples:
    >>> from easrl.config import ActionSpaceConfig, EnvConfig, SACConfig, TrainConfig
    >>> cfg = TrainConfig(env=EnvConfig(name="FetchReach"), algo=SACConfig())
    >>> choices = RunChoices.resolve(cfg)
    >>> choices.her, choices.critic_input, choices.policy_keys
    (True, 'macro', ('observation', 'desired_goal', 'achieved_goal'))
    >>> RunChoices.resolve(TrainConfig(action_space=ActionSpaceConfig(
    ...     name="primitive", kind="primitive"))).critic_input
    'latent'
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from easrl.agents.networks import GOAL_KEYS
from easrl.config import TrainConfig
from easrl.envs import goal_value_bounds, is_fetch, is_goal_conditioned, relabel_reward_fn


@dataclass(frozen=True)
class RunChoices:
    """A run's derived choices (:meth:`resolve` them from its config once).

    Attributes:
        algo: ``"sac"`` or ``"ppo"``.
        goal_task: the task is a goal-conditioned gym task, Fetch or PointMaze (goal rewards
            for HER, one evaluation env).
        has_decoder: the action space decodes latents (every kind but ``primitive``).
        policy_keys: the observation keys the policy reads (the goal too on
            goal-conditioned tasks).
        her: hindsight relabelling is on (``her``; ``None``: on for goal-conditioned tasks).
        critic_input: what SAC's critics see of an action, ``algo.critic.input`` resolved:
            ``"auto"`` is ``"macro"`` on position-controlled tasks (``env.position_control``;
            ``None``: Fetch), else ``"latent"``; without a decoder always ``"latent"``.
        sub_macro_samples: sub-macro pieces per executed macro (0: off; only with a
            ``"macro"`` critic).
        value_bounds: the range of the task's discounted returns SAC clips its TD targets
            to (``algo.critic.clip_targets`` on a goal-conditioned task), else ``None``.
        prior: the skill prior's kind (``"none"``, ``"standard"``, ``"learned"``).
        demo_env: the task whose demos the agent uses (demo replay, the learned prior):
            ``algo.demos.env``, else the decoder's ``env.demo_env``.
        demo_fraction: the demo share of SAC's batches (0: off; PPO: 0).
        bc_on_demo_steps: behaviour cloning toward the demo's own steps (a latent action
            space with ``algo.demos.bc_target: steps``): demo windows keep their next actions.
        eval_envs: worlds of the evaluation env (Fetch: 1, episodes one after another).
        init_random_frames: SAC's warm-up in policy steps (PPO: 0).

    Examples:
        >>> from easrl.config import EnvConfig, PPOConfig, TrainConfig
        >>> cw = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly",
        ...     goal_conditioned=False), algo=PPOConfig())
        >>> choices = RunChoices.resolve(cw)
        >>> choices.algo, choices.goal_task, choices.her, choices.eval_envs
        ('ppo', False, False, 20)
    """

    algo: str
    goal_task: bool
    has_decoder: bool
    policy_keys: tuple[str, ...]
    her: bool
    critic_input: str
    sub_macro_samples: int
    value_bounds: tuple[float | None, float | None] | None
    prior: str
    demo_env: str
    demo_fraction: float
    bc_on_demo_steps: bool
    eval_envs: int
    init_random_frames: int

    @classmethod
    def resolve(cls, cfg: TrainConfig) -> RunChoices:
        """The choices of ``cfg`` (a :class:`~easrl.config.TrainConfig` or its OmegaConf form)."""
        algo, env = cfg.algo, cfg.env
        sac = algo.name == "sac"
        goal_task = is_goal_conditioned(env.name)
        has_decoder = cfg.action_space.kind != "primitive"
        critic = "latent"
        if sac and has_decoder:
            critic = str(algo.critic.input)
            if critic == "auto":
                control = env.position_control  # None: Fetch's mocap displacements
                position = is_fetch(env.name) if control is None else bool(control)
                critic = "macro" if position else "latent"
        bounds = None
        if sac and bool(algo.critic.clip_targets) and goal_task:
            bounds = goal_value_bounds(env.name, float(algo.gamma), bool(env.sparse))
        samples = int(algo.critic.sub_macro_samples) if sac and critic == "macro" else 0
        demo_env = (algo.demos.env if sac else None) or env.demo_env
        return cls(
            algo=str(algo.name),
            goal_task=goal_task,
            has_decoder=has_decoder,
            policy_keys=tuple(GOAL_KEYS) if env.goal_conditioned else ("observation",),
            her=bool(env.goal_conditioned) if cfg.her is None else bool(cfg.her),
            critic_input=critic,
            sub_macro_samples=samples,
            value_bounds=bounds,
            prior=str(algo.prior.kind),
            demo_env=str(demo_env),
            demo_fraction=float(algo.demos.fraction) if sac else 0.0,
            bc_on_demo_steps=sac
            and has_decoder
            and float(algo.demos.bc_weight) > 0.0
            and algo.demos.bc_target == "steps",
            eval_envs=1 if goal_task else int(cfg.eval_episodes),
            init_random_frames=int(algo.schedule.init_random_frames) if sac else 0,
        )


def goal_reward_fn(
    env_name: str, sparse: bool
) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """A goal-conditioned task's per-step reward ``(achieved, desired) -> reward``, for
    relabelling (:func:`easrl.envs.relabel_reward_fn`).

    Examples:
        >>> import torch
        >>> reward = goal_reward_fn("FetchReach", sparse=True)
        >>> reward(torch.zeros(1, 3), torch.ones(1, 3)).tolist()
        [-1.0]
    """
    return relabel_reward_fn(env_name, sparse=bool(sparse))
