"""One builder per component of a training run, and :class:`RunParts`, what a run is made of.

:func:`make_run` resolves the config's choices once (:class:`~easrl.train.choices.RunChoices`)
and calls the builders in a fixed order, which fixes the run's random streams (building an
env or a network draws from torch's global generator): seed everything, the relabelling
(its own generators, ``seed + 1`` for HER and ``seed + 2`` for sub-macro draws), the env,
the evaluation env (``seed + 10000``), the agent, the demo windows of
``algo.demos.fraction`` (their own generator, ``seed + 3``), its update. The loop
(:func:`easrl.train.loop.train`) then only calls what these return; where SAC and PPO
differ, it is here. The decoder (:mod:`easrl.train.decoder_builder`) and the parts made
of demos (:mod:`easrl.train.demo_builders`) have their own modules.

Examples:
    >>> import tempfile
    >>> from easrl.config import SACConfig, TrainConfig, EnvConfig, ActionSpaceConfig
    >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly", goal_conditioned=False),
    ...     algo=SACConfig(hidden=[16]), action_space=ActionSpaceConfig(name="primitive",
    ...     kind="primitive"))
    >>> run = make_run(cfg, tempfile.mkdtemp())
    >>> type(run.agent).__name__, type(run.relabel).__name__, run.replay is run.agent.buffer
    ('SACAgent', 'ReplayRelabelling', True)
"""

from __future__ import annotations

import functools
import os
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.data import ReplayBuffer
from torchrl.envs import EnvBase, EnvCreator, ParallelEnv, RewardSum, TransformedEnv

from easrl.agents.demo_replay import DemoReplay
from easrl.agents.her import HindsightRelabeller
from easrl.agents.networks import observation_sizes
from easrl.agents.ppo import PPOAgent, make_ppo
from easrl.agents.relabel import KeepBatch, ReplayRelabelling
from easrl.agents.sac import SACAgent, make_sac
from easrl.agents.sac_schedule import SACUpdateSchedule
from easrl.agents.sub_macro import SubMacroRelabeller
from easrl.config import TrainConfig
from easrl.decoders.base import ActionSequenceDecoder
from easrl.envs import make_env as make_task_env
from easrl.train.choices import RunChoices, goal_reward_fn
from easrl.train.decoder_builder import apply_min_macro_length
from easrl.train.demo_builders import make_demo_replay, make_prior, random_streams_kept
from easrl.train.evaluation import SuccessFn, success_fn_for
from easrl.train.progress import Progress

Update = Callable[[Sequence[TensorDictBase], int, int], dict[str, float]]
"""``update(transitions, env_steps, decisions) -> stats``: learn from one collected batch's
transitions (what the relabelling made of it, already stored in the replay buffer if the
agent has one), which ran ``env_steps`` primitive steps in ``decisions`` policy steps."""


def seed_everything(seed: int) -> None:
    """Seed torch's, NumPy's and Python's global generators."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


# -- the builders, in the order make_run calls them ----------------------------------------
def make_relabel(
    cfg: TrainConfig, choices: RunChoices, decoder: ActionSequenceDecoder | None
) -> ReplayRelabelling | KeepBatch:
    """SAC's replay relabelling (HER, then sub-macro pieces, each when on); PPO keeps batches.

    Sub-macro pieces need a critic that sees only the macro action (it has no ``z`` to
    score a piece by), i.e. ``critic_input`` ``"macro"`` and ``algo.critic.sub_macro_samples > 0``.
    """
    if choices.algo != "sac":
        return KeepBatch()
    seed = int(cfg.seed)
    gamma, reward_mode = float(cfg.algo.gamma), cfg.action_space.reward_mode
    her = sub_macro = None
    if choices.her:
        if not choices.goal_task:
            raise ValueError("her=true needs a goal-conditioned env (Fetch, PointMaze)")
        her = HindsightRelabeller(
            goal_reward_fn(cfg.env.name, cfg.env.sparse),
            k=int(cfg.her_k),
            reward_mode=reward_mode,
            gamma=gamma,
            generator=torch.Generator().manual_seed(seed + 1),
        )
    if choices.sub_macro_samples > 0:
        sub_macro = SubMacroRelabeller(
            decoder,
            samples=choices.sub_macro_samples,
            gamma=gamma,
            reward_mode=reward_mode,
            reward_fn=goal_reward_fn(cfg.env.name, cfg.env.sparse) if choices.goal_task else None,
            generator=torch.Generator().manual_seed(seed + 2),
        )
    return ReplayRelabelling(her, sub_macro)


def make_env(
    cfg: TrainConfig,
    decoder: ActionSequenceDecoder | None,
    num_envs: int,
    seed: int,
    reward_mode: str | None = None,
    stack_steps: bool = False,
    workers: int = 1,
) -> EnvBase:
    """The env the policy acts in: the task, through the latent transform unless primitive.

    A :class:`~torchrl.envs.RewardSum` is appended (``"episode_reward"`` for logs).
    ``stack_steps`` keeps each macro action's per-step observations (for relabelling).
    With ``workers`` > 1 (the training env: ``env.num_workers``) the ``num_envs`` worlds are
    stepped by that many worker processes (a :class:`~torchrl.envs.ParallelEnv`), each
    holding its share of the worlds *and its own copy of the latent transform*, so a macro
    action's decoded steps run inside the worker and only the macro's outcome crosses the
    process boundary.
    """
    workers = int(workers)
    if workers > 1:
        if num_envs % workers:
            raise ValueError(
                f"env.num_envs={num_envs} worlds cannot be split evenly over "
                f"env.num_workers={workers} worker processes; make num_envs a multiple of it"
            )
        make = functools.partial(
            _worker_env, cfg, decoder, num_envs // workers, None, reward_mode, stack_steps
        )
        env: EnvBase = ParallelEnv(workers, EnvCreator(make), device=cfg.device)
        env.set_seed(int(seed))  # worker i: seed + i * (its worlds), as SerialEnv seeds worlds
    else:
        env = _worker_env(cfg, decoder, num_envs, int(seed), reward_mode, stack_steps)
    return TransformedEnv(env, RewardSum())


def _worker_env(
    cfg: TrainConfig,
    decoder: ActionSequenceDecoder | None,
    num_envs: int,
    seed: int | None,
    reward_mode: str | None,
    stack_steps: bool,
) -> EnvBase:
    """The task's ``num_envs`` worlds (seeded with ``seed``; ``None``: the ``ParallelEnv``
    seeds its workers) through the latent transform, unless the actions are primitive."""
    base = make_task_env(
        cfg.env.name,
        num_envs=num_envs,
        seed=seed,
        device=cfg.device,
        max_episode_steps=cfg.env.max_episode_steps,
        sparse=cfg.env.sparse,
        time_penalty=float(cfg.env.time_penalty),
        **dict(cfg.env.physics),
    )
    if cfg.action_space.kind == "primitive":
        return base
    if decoder is None:
        raise ValueError(f"action_space.kind={cfg.action_space.kind!r} needs a decoder")
    from easrl.transform import LatentActionTransform

    transform = LatentActionTransform(
        decoder,
        latent_low=cfg.action_space.latent_low,
        latent_high=cfg.action_space.latent_high,
        reward_mode=reward_mode or cfg.action_space.reward_mode,
        gamma=cfg.algo.gamma,
        stack_steps=stack_steps,
        stack_keys=["achieved_goal"] if stack_steps else None,
    )
    return TransformedEnv(base, transform)


def make_eval_env(
    cfg: TrainConfig, choices: RunChoices, decoder: ActionSequenceDecoder | None
) -> EnvBase:
    """The evaluation env: returns summed in primitive rewards, seeded ``seed + 10000``.

    One Fetch env (episodes one after another), or ``eval_episodes`` ContinuousWorld worlds.
    """
    return make_env(cfg, decoder, choices.eval_envs, int(cfg.seed) + 10_000, reward_mode="sum")


def make_agent(
    cfg: TrainConfig,
    choices: RunChoices,
    env: EnvBase,
    decoder: ActionSequenceDecoder | None,
    run_dir: Path,
    precomputed_features: bool = False,
) -> SACAgent | PPOAgent:
    """``algo.name``'s agent for ``env``'s observations and actions.

    SAC's critics see what ``choices.critic_input`` says; ``precomputed_features``: they
    read a replayed transition's ``"macro_features"`` (sub-macro relabelling). With
    ``algo.prior.kind`` the policy is regularised toward :func:`make_prior`'s prior (a
    learned one comes from the artifact cache, where the decoder's builder put it).
    """
    sizes = observation_sizes(env, list(choices.policy_keys))
    action_spec = env.action_spec_unbatched
    smdp = bool(cfg.action_space.smdp)
    prior = None
    if choices.prior != "none":
        with random_streams_kept():  # a prior not cached yet is fitted off the run's streams
            prior, _ = make_prior(cfg, decoder, obs_size=sizes["observation"])
    if choices.algo != "sac":
        return make_ppo(sizes, action_spec, cfg.algo, smdp=smdp, prior=prior)
    critic = choices.critic_input
    return make_sac(
        sizes,
        action_spec,
        cfg.algo,
        smdp=smdp,
        scratch_dir=str(run_dir / "buffer"),
        macro_decoder=decoder if critic != "latent" else None,
        macro_only=critic == "macro",
        precomputed_features=precomputed_features,
        value_bounds=choices.value_bounds,
        prior=prior,
    )


def make_update(
    cfg: TrainConfig,
    agent: SACAgent | PPOAgent,
    progress: Progress,
    demo_replay: DemoReplay | None = None,
) -> Update:
    """The agent's :data:`Update`; it counts its gradient updates in ``progress.updates``.

    SAC: its :class:`~easrl.agents.sac_schedule.SACUpdateSchedule` (warm-up, updates per
    unit of collected data, actor delay, the prior start; ``demo_replay`` fills its share of
    every gradient batch). PPO takes its epochs over the one on-policy batch (one update).
    """
    if isinstance(agent, SACAgent):
        return SACUpdateSchedule(agent, agent.cfg, progress, cfg.device, demo_replay)

    def ppo_update(
        transitions: Sequence[TensorDictBase], env_steps: int, decisions: int
    ) -> dict[str, float]:
        (batch,) = transitions
        stats = agent.update(batch)
        progress.updates += 1
        return {f"train/{k}": v for k, v in stats.items()}

    return ppo_update


def make_collector(
    cfg: TrainConfig,
    choices: RunChoices,
    env: EnvBase,
    policy: TensorDictModule,
    progress: Progress,
) -> Collector:
    """A collector of ``frames_per_batch`` policy steps (a multiple of ``env.num_envs``).

    SAC's first ``init_random_frames`` policy steps (those not yet taken, rounded up to whole
    batches) are random actions. A resumed run starts fresh episodes from a seed that
    depends on the progress made (``seed + 7919 * iteration``).
    """
    n_envs = max(1, int(cfg.env.num_envs))
    frames = max(n_envs, (int(cfg.algo.frames_per_batch) // n_envs) * n_envs)
    init_random = max(0, choices.init_random_frames - progress.policy_steps)
    init_random = (init_random + frames - 1) // frames * frames
    env.set_seed(int(cfg.seed) + 7919 * int(progress.iteration))
    return Collector(
        env,
        policy,
        frames_per_batch=frames,
        total_frames=-1,
        init_random_frames=init_random or None,
        device=cfg.device,
        auto_register_policy_transforms=False,
    )


# -- one run ------------------------------------------------------------------------------
@dataclass
class RunParts:
    """Everything one training run is made of: its built components and its progress.

    ``progress`` (the counters, :class:`~easrl.train.progress.Progress`), ``history`` (one
    row per evaluation) and ``wandb_id`` change as the run goes and are checkpointed with
    the agent's weights, the replay buffer and the relabelling draws
    (:mod:`easrl.train.checkpointing`).

    Examples:
        >>> import tempfile
        >>> from easrl.config import PPOConfig, TrainConfig, EnvConfig, ActionSpaceConfig
        >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly",
        ...     goal_conditioned=False), algo=PPOConfig(hidden=[8]),
        ...     action_space=ActionSpaceConfig(name="primitive", kind="primitive"))
        >>> run = make_run(cfg, tempfile.mkdtemp())
        >>> run.replay is None, run.progress.env_steps, run.history
        (True, 0, [])
    """

    cfg: TrainConfig
    choices: RunChoices
    run_dir: Path
    decoder: ActionSequenceDecoder | None
    decoder_info: dict[str, Any]
    env: EnvBase
    eval_env: EnvBase
    agent: SACAgent | PPOAgent
    relabel: ReplayRelabelling | KeepBatch
    update: Update
    replay: ReplayBuffer | None
    success_fn: SuccessFn
    progress: Progress = field(default_factory=Progress)
    history: list[dict[str, float]] = field(default_factory=list)
    wandb_id: str | None = None
    demo_replay: DemoReplay | None = None


def make_run(
    cfg: TrainConfig,
    run_dir: str | os.PathLike,
    decoder: ActionSequenceDecoder | None = None,
    decoder_info: dict[str, Any] | None = None,
) -> RunParts:
    """Seed, then build one run's components in the order that fixes its random streams.

    Args:
        cfg: a :class:`~easrl.config.TrainConfig` (or its OmegaConf form).
        run_dir: the run's folder (created; logs, ``checkpoint.pt``, ``metrics.json``).
        decoder: the decoder of a non-primitive action space
            (:func:`easrl.train.decoder_builder.make_decoder`); its ``min_length`` is set
            here (:func:`~easrl.train.decoder_builder.apply_min_macro_length`).
        decoder_info: where it came from (recorded in the checkpoint and the summary).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    choices = RunChoices.resolve(cfg)
    torch.set_num_threads(int(cfg.threads))
    seed_everything(int(cfg.seed))
    apply_min_macro_length(cfg, decoder)
    relabel = make_relabel(cfg, choices, decoder)
    stack_steps = relabel.needs_step_stacks and decoder is not None
    env = make_env(
        cfg,
        decoder,
        int(cfg.env.num_envs),
        int(cfg.seed),
        stack_steps=stack_steps,
        workers=int(cfg.env.num_workers),
    )
    eval_env = make_eval_env(cfg, choices, decoder)
    agent = make_agent(cfg, choices, env, decoder, run_dir, relabel.sub_macro is not None)
    obs_size = observation_sizes(env, ["observation"])["observation"]
    demo_replay = make_demo_replay(cfg, decoder, obs_size)
    progress = Progress()
    return RunParts(
        cfg=cfg,
        choices=choices,
        run_dir=run_dir,
        decoder=decoder,
        decoder_info=decoder_info or {},
        env=env,
        eval_env=eval_env,
        agent=agent,
        relabel=relabel,
        update=make_update(cfg, agent, progress, demo_replay),
        replay=agent.buffer if isinstance(agent, SACAgent) else None,
        success_fn=success_fn_for(cfg.env.name),
        progress=progress,
        demo_replay=demo_replay,
    )
