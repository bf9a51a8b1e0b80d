"""One builder per component of a training run, and :class:`RunParts`, what a run is made of.

:func:`make_run` calls the builders in a fixed order, which fixes the run's random streams
(building an env or a network draws from torch's global generator): seed everything, the
relabelling (its own generators, ``seed + 1`` for HER and ``seed + 2`` for sub-macro
draws), the env, the evaluation env (``seed + 10000``), the agent, the demo windows of
``algo.demo_fraction`` (their own generator, ``seed + 3``), its update. The loop
(:func:`easrl.train.loop.train`) then only calls what these return; where SAC and PPO
differ, it is here.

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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.data import ReplayBuffer
from torchrl.envs import EnvBase, RewardSum, TransformedEnv

from easrl.agents.demo_replay import DemoReplay, demo_transitions
from easrl.agents.her import HindsightRelabeller
from easrl.agents.networks import GOAL_KEYS, observation_sizes
from easrl.agents.ppo import PPOAgent, make_ppo
from easrl.agents.relabel import KeepBatch, ReplayRelabelling
from easrl.agents.sac import SACAgent, make_sac
from easrl.agents.sub_macro import SubMacroRelabeller
from easrl.decoders.base import ActionSequenceDecoder
from easrl.envs import FETCH_IDS, is_fetch
from easrl.envs import make_env as make_task_env
from easrl.train.evaluation import SuccessFn, success_fn_for

MIN_UPDATE_BATCH = 32  # SAC updates start once the buffer holds this many transitions
SIMPLE_DECODERS = ("raw_chunk", "action_repeat")  # built from the action space, not learned

Relabel = Callable[[TensorDictBase], list[TensorDictBase]]
Update = Callable[[list[TensorDictBase], int, int], dict[str, float]]
"""``update(transitions, env_steps, decisions) -> stats``: learn from one collected batch's
transitions (what :data:`Relabel` made of it), which ran ``env_steps`` primitive steps in
``decisions`` policy steps."""


# -- what the config resolves to ----------------------------------------------------------
def policy_keys(cfg: Any) -> list[str]:
    """Observation keys the policy reads: the goal too on goal-conditioned tasks."""
    return list(GOAL_KEYS) if cfg.env.goal_conditioned else ["observation"]


def her_enabled(cfg: Any) -> bool:
    """HER is on by default for goal-conditioned (Fetch) tasks, off by ``her=false``."""
    return bool(cfg.env.goal_conditioned) if cfg.her is None else bool(cfg.her)


def critic_input(cfg: Any, decoder: ActionSequenceDecoder | None) -> str:
    """What SAC's critics see of an action: ``"latent"``, ``"latent+macro"`` or ``"macro"``.

    ``algo.critic_input`` resolved: ``"auto"`` is ``"macro"`` on position-controlled tasks
    (``env.position_control``: a macro's summed actions are where it goes) and ``"latent"``
    elsewhere; without a decoder (primitive actions) it is always ``"latent"`` (the action).
    See :class:`easrl.agents.networks.MacroFeatures`.
    """
    choice = str(getattr(cfg.algo, "critic_input", "latent"))
    if decoder is None:
        return "latent"
    if choice == "auto":
        position = getattr(cfg.env, "position_control", None)
        position = is_fetch(cfg.env.name) if position is None else bool(position)
        return "macro" if position else "latent"
    return choice


def goal_reward_fn(cfg: Any) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    """The task's per-step reward ``(achieved, desired) -> reward`` (Fetch), for relabelling."""
    from easrl.envs.fetch import fetch_compute_reward

    return functools.partial(
        fetch_compute_reward,
        FETCH_IDS[cfg.env.name],
        reward_type="sparse" if cfg.env.sparse else "dense",
    )


def value_bounds(cfg: Any) -> tuple[float | None, float | None] | None:
    """The range every discounted return of the task lies in, or None if not known.

    Fetch rewards are never positive, and the sparse ones are -1 or 0 per primitive step, so
    returns lie in ``[-1 / (1 - gamma), 0]`` (``(None, 0)`` for dense); SAC clips its TD
    targets to it (:class:`easrl.agents.sac.BoundedTargetSACLoss`), as the original HER does,
    when ``algo.clip_targets`` is true (default off: the key is read if the config has it).
    """
    if not bool(getattr(cfg.algo, "clip_targets", False)) or not is_fetch(cfg.env.name):
        return None
    if cfg.env.sparse:
        return (-1.0 / (1.0 - float(cfg.algo.gamma)), 0.0)
    return (None, 0.0)


def seed_everything(seed: int) -> None:
    """Seed torch's, NumPy's and Python's global generators."""
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


# -- the builders, in the order make_run calls them ----------------------------------------
def action_space_of(cfg: Any) -> tuple[list[float], list[float], int]:
    """``(low, high, dim)`` of the task's primitive actions (from a probe env)."""
    probe = make_task_env(cfg.env.name, max_episode_steps=cfg.env.max_episode_steps)
    spec = probe.action_spec_unbatched
    low, high = spec.space.low.tolist(), spec.space.high.tolist()
    probe.close()
    return low, high, int(spec.shape[-1])


def make_decoder(
    cfg: Any,
    action_low: Any,
    action_high: Any,
    action_dim: int,
    progress: bool = True,
    decoder_path: str | os.PathLike | None = None,
) -> tuple[ActionSequenceDecoder | None, dict[str, Any]]:
    """The decoder a training config asks for (``None`` for primitive actions) and its record.

    ``action_low``, ``action_high``, ``action_dim``: the task's primitive action box
    (:func:`action_space_of`). A saved decoder is loaded from ``decoder_path`` (the one a
    checkpoint recorded) or ``action_space.decoder_path``; the non-learned baselines are
    built from the action space; learned decoders come from the artifact cache (built on
    first use, see :func:`easrl.decoders.build.ensure_decoder`).
    """
    from easrl.decoders.base import load_decoder
    from easrl.decoders.build import ensure_decoder
    from easrl.decoders.simple import build_simple_decoder
    from easrl.errors import SpecMismatchError

    space = cfg.action_space
    if space.kind == "primitive":
        return None, {"kind": "primitive"}
    learned_prior = prior_kind(cfg) == "learned"
    if learned_prior:  # refuse before anything is fitted
        check_prior_fits_env(cfg, progress)
    path = decoder_path or space.decoder_path
    if path:
        dec = load_decoder(path, expected_action_dim=action_dim)
        info = {"path": str(path), "cached": True, "kind": dec.kind}
        if learned_prior:
            info["prior"] = make_prior(cfg, dec, progress=progress)[1]
        return dec, identified(dec, info)
    if space.kind in SIMPLE_DECODERS:
        dec = build_simple_decoder(
            space.kind,
            action_dim,
            action_low,
            action_high,
            chunk_length=int(space.chunk_length),
            max_repeat=int(space.max_repeat),
        )
        return dec, identified(dec, {"kind": space.kind})
    from easrl.config import to_plain

    decoder_cfg = to_plain(cfg.decoder)
    expected = {"latent": "favae"}.get(space.kind, space.kind)
    if decoder_cfg.get("kind") != expected:
        raise ValueError(
            f"action_space={space.name} needs decoder.kind={expected!r} but the decoder group "
            f"gives {decoder_cfg.get('kind')!r}; add decoder={expected} to the command line"
        )
    dec, info = ensure_decoder(
        decoder_cfg,
        cfg.env.demo_env,
        int(cfg.demos.n_episodes),
        int(cfg.demos.seed),
        cfg.artifacts_dir,
        progress=progress,
        action_dim=action_dim,
    )
    if dec.action_dim != action_dim:
        raise SpecMismatchError(
            f"the decoder decodes {dec.action_dim}-d actions but {cfg.env.name} takes "
            f"{action_dim}-d actions; set env.demo_env to a task with the same action space"
        )
    if learned_prior:  # fitted once with the decoder, cached beside it
        info = {**info, "prior": make_prior(cfg, dec, progress=progress)[1]}
    return dec, identified(dec, info)


def apply_min_macro_length(cfg: Any, decoder: ActionSequenceDecoder | None) -> None:
    """Set ``decoder.min_length`` to ``action_space.min_macro_length`` (the env's transform
    and the critic's macro features then execute and score the same floored macros).

    Raises:
        ValueError: the floor exceeds the decoder's longest macro action.

    Examples:
        >>> from easrl.config import ActionSpaceConfig, TrainConfig
        >>> from easrl.decoders import ActionRepeatDecoder
        >>> dec = ActionRepeatDecoder(action_dim=2, max_repeat=8)
        >>> apply_min_macro_length(TrainConfig(action_space=ActionSpaceConfig(
        ...     min_macro_length=3)), dec)
        >>> dec.min_length
        3
    """
    if decoder is None:
        return
    floor = int(getattr(cfg.action_space, "min_macro_length", 1) or 1)
    if floor > decoder.max_length:
        raise ValueError(
            f"action_space.min_macro_length={floor} exceeds the decoder's longest macro "
            f"action ({decoder.max_length} env steps); use a value in [1, {decoder.max_length}]"
        )
    decoder.min_length = floor


def identified(decoder: ActionSequenceDecoder, info: dict[str, Any]) -> dict[str, Any]:
    """``info`` with the decoder file's absolute path and the decoder's fingerprint.

    The fingerprint is the content hash of the decoder's kind, config and weights: a run
    resumed or evaluated from another folder finds the file, and a checkpoint refuses a
    decoder other than the one it was trained with (:func:`easrl.train.checkpointing.load`).

    Examples:
        >>> from easrl.decoders import RawChunkDecoder
        >>> a = identified(RawChunkDecoder(2, 3), {"kind": "raw_chunk"})["fingerprint"]
        >>> a == identified(RawChunkDecoder(2, 3), {})["fingerprint"], a.startswith("sha256:")
        (True, True)
    """
    from easrl.checkpoint import content_hash

    out = dict(info)
    if out.get("path"):
        out["path"] = str(Path(out["path"]).resolve())
    state = {k: v.detach().cpu() for k, v in decoder.state_dict().items()}
    out["fingerprint"] = content_hash(
        {"kind": decoder.kind, "config": decoder.config(), "state": state}
    )
    return out


def prior_kind(cfg: Any) -> str:
    """``algo.prior``: ``"none"`` (also for configs that predate the option), ``"standard"``
    or ``"learned"``."""
    return str(getattr(cfg.algo, "prior", "none") or "none")


def observation_size_of(cfg: Any) -> int:
    """The task's ``"observation"`` feature size (from a probe env)."""
    probe = make_task_env(cfg.env.name, max_episode_steps=cfg.env.max_episode_steps)
    size = int(probe.observation_spec["observation"].shape[-1])
    probe.close()
    return size


def agent_demo_env(cfg: Any) -> str:
    """The task whose demos the agent uses (demo replay, the learned prior): ``algo.demo_env``,
    else the decoder's own ``env.demo_env``."""
    return getattr(cfg.algo, "demo_env", None) or cfg.env.demo_env


def _run_demos(cfg: Any, env_name: str, progress: bool | None = None) -> tuple[Any, Any]:
    """``(demos, folder)`` of ``env_name`` (``cfg.demos``' count and seed; cached), drawn off
    the run's random streams (``progress``: a bar while collecting; ``None``: ``cfg.progress``)."""
    from easrl.decoders.build import ensure_demos

    with torch.random.fork_rng(devices=[]):  # demos not cached yet leave the run's streams
        np_state, py_state = np.random.get_state(), random.getstate()
        demos, path = ensure_demos(
            env_name,
            int(cfg.demos.n_episodes),
            int(cfg.demos.seed),
            cfg.artifacts_dir,
            progress=bool(cfg.progress if progress is None else progress),
        )
        np.random.set_state(np_state)
        random.setstate(py_state)
    return demos, path


def check_prior_fits_env(cfg: Any, progress: bool = False) -> None:
    """Refuse ``algo.prior=learned`` when the demos' observations differ from the task's.

    Collects (or reuses) the demos, so it runs before the decoder is fitted.
    """
    from easrl.decoders.build import check_prior_observations, demo_observation_size

    demo_env = agent_demo_env(cfg)
    demos, _ = _run_demos(cfg, demo_env, progress)
    check_prior_observations(
        demo_observation_size(demos), observation_size_of(cfg), demo_env, cfg.env.name
    )


def make_prior(
    cfg: Any,
    decoder: ActionSequenceDecoder | None,
    obs_size: int | None = None,
    progress: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """The skill prior ``algo.prior`` asks for (``None`` for ``"none"``) and its record.

    ``"standard"`` is ``N(0, I)`` over the decoder's latents; ``"learned"`` is fitted on
    ``algo.demo_env``'s demos (``None``: the decoder's own, ``env.demo_env``) once and
    cached (:func:`easrl.decoders.build.ensure_prior`; a second call loads the cached
    file). ``obs_size``: the env's ``"observation"`` size (read from a probe env when not
    given), checked against the demos'.
    """
    kind = prior_kind(cfg)
    if kind == "none":
        return None, {"kind": "none"}
    if decoder is None:
        raise ValueError(
            f"algo.prior={kind} is a prior over a decoder's latents and this run has no "
            "decoder (action_space=primitive); use algo.prior=none"
        )
    if kind == "standard":
        from easrl.decoders.prior import StandardNormalPrior

        return StandardNormalPrior(decoder.latent_dim), {"kind": "standard"}
    if kind != "learned":
        raise ValueError(f"algo.prior={kind!r} is unknown; pick one of none, standard, learned")
    from easrl.config import to_plain
    from easrl.decoders.build import ensure_prior

    segmentation = (to_plain(cfg.decoder) or {}).get("segmentation") if cfg.decoder else None
    prior, info = ensure_prior(
        decoder,
        agent_demo_env(cfg),
        int(cfg.demos.n_episodes),
        int(cfg.demos.seed),
        cfg.artifacts_dir,
        target_obs_size=obs_size if obs_size is not None else observation_size_of(cfg),
        target_env=cfg.env.name,
        segmentation=segmentation,
        progress=progress,
    )
    return prior, {"kind": "learned", **info}


def make_demo_replay(
    cfg: Any, decoder: ActionSequenceDecoder | None, obs_size: int
) -> DemoReplay | None:
    """The demo transitions ``algo.demo_fraction`` mixes into SAC's batches (``None``: off).

    The windows of ``algo.demo_env``'s demos (``None``: ``env.demo_env``'s, the decoder's own;
    :func:`~easrl.agents.demo_replay.demo_transitions`): macro transitions of the decoder's
    segment lengths for a latent action space, whose critics must then read macro features
    (``critic_input`` ``macro``, with sub-macro relabelling's precomputed features); one-step
    transitions for primitive actions. The demos of another task than the decoder's (e.g.
    FetchReach's own, under the pick-and-place decoder) take their window lengths from the
    decoder's demo segments all the same. They are cut with their own generator
    (``seed + 3``), so they are the same on every resume.

    Raises:
        SpecMismatchError: the demos' observations differ from the task's, or the critics
            read latents (no demo window has one).
    """
    fraction = float(getattr(cfg.algo, "demo_fraction", 0.0) or 0.0)
    if cfg.algo.name != "sac" or fraction == 0.0:
        return None
    from easrl.decoders.build import demo_observation_size
    from easrl.errors import SpecMismatchError

    demo_env = agent_demo_env(cfg)
    demos, demo_path = _run_demos(cfg, demo_env)
    size = demo_observation_size(demos)
    if size != int(obs_size):
        raise SpecMismatchError(
            f"algo.demo_fraction: the demos of {demo_env} have {size}-d observations but "
            f"{cfg.env.name} gives {obs_size}-d ones; set algo.demo_env={cfg.env.name} (its "
            "own demos), or algo.demo_fraction=0"
        )
    segment_lengths = latent_dim = None
    max_length = 1
    if decoder is not None:
        if critic_input(cfg, decoder) != "macro" or not int(cfg.algo.sub_macro_samples):
            raise SpecMismatchError(
                "algo.demo_fraction replays demo action sequences, which have no latent: the "
                "critics must read macro features only; set algo.critic_input=macro and "
                "algo.sub_macro_samples > 0, or algo.demo_fraction=0"
            )
        if demo_env == cfg.env.demo_env:
            own, own_path = demos, demo_path
        else:  # the decoder's own demos, for its segments' lengths
            own, own_path = _run_demos(cfg, cfg.env.demo_env)
        segment_lengths = _segment_lengths(decoder, own, own_path)
        max_length, latent_dim = int(decoder.max_length), int(decoder.latent_dim)
    transitions = demo_transitions(
        demos.td,
        goal_reward_fn(cfg),
        segment_lengths,
        max_length,
        latent_dim,
        windows_per_step=int(cfg.algo.demo_windows),
        her_k=int(cfg.her_k) if her_enabled(cfg) else 0,
        gamma=float(cfg.algo.gamma),
        reward_mode=cfg.action_space.reward_mode,
        generator=torch.Generator().manual_seed(int(cfg.seed) + 3),
        # behaviour cloning of the steps a macro runs needs the demo's own next actions
        continuation=decoder is not None
        and float(getattr(cfg.algo, "bc_weight", 0.0) or 0.0) > 0.0
        and getattr(cfg.algo, "bc_target", "window") == "steps",
    )
    return DemoReplay(transitions, fraction)


def _segment_lengths(decoder: ActionSequenceDecoder, demos: Any, path: Any) -> list[int]:
    """The lengths of the decoder's segments of its demos ``demos`` (stored at ``path``): its
    recorded cuts (:func:`~easrl.decoders.build.recorded_cut_points`), else its ``L_max``."""
    from easrl.decoders.build import recorded_cut_points

    episodes = demos.episode_lengths
    cuts = recorded_cut_points(decoder, path, len(episodes))
    if cuts is None:
        return [int(decoder.max_length)]
    lengths = []
    for points, total in zip(cuts, episodes):
        bounds = [0, *sorted(int(c) for c in points), int(total)]
        lengths += [b - a for a, b in zip(bounds, bounds[1:]) if b > a]
    return lengths


def make_relabel(cfg: Any, decoder: ActionSequenceDecoder | None) -> ReplayRelabelling | KeepBatch:
    """SAC's replay relabelling (HER, then sub-macro pieces, each when on); PPO keeps batches.

    Sub-macro pieces need a critic that sees only the macro action (it has no ``z`` to
    score a piece by), i.e. ``critic_input`` ``"macro"`` and ``algo.sub_macro_samples > 0``.
    """
    if cfg.algo.name != "sac":
        return KeepBatch()
    seed = int(cfg.seed)
    gamma, reward_mode = float(cfg.algo.gamma), cfg.action_space.reward_mode
    her = sub_macro = None
    if her_enabled(cfg):
        if not is_fetch(cfg.env.name):
            raise ValueError("her=true needs a goal-conditioned Fetch env")
        her = HindsightRelabeller(
            goal_reward_fn(cfg),
            k=int(cfg.her_k),
            reward_mode=reward_mode,
            gamma=gamma,
            generator=torch.Generator().manual_seed(seed + 1),
        )
    samples = int(getattr(cfg.algo, "sub_macro_samples", 0) or 0)
    if samples > 0 and critic_input(cfg, decoder) == "macro":
        sub_macro = SubMacroRelabeller(
            decoder,
            samples=samples,
            gamma=gamma,
            reward_mode=reward_mode,
            reward_fn=goal_reward_fn(cfg) if is_fetch(cfg.env.name) else None,
            generator=torch.Generator().manual_seed(seed + 2),
        )
    return ReplayRelabelling(her, sub_macro)


def make_env(
    cfg: Any,
    decoder: ActionSequenceDecoder | None,
    num_envs: int,
    seed: int,
    reward_mode: str | None = None,
    stack_steps: bool = False,
) -> EnvBase:
    """The env the policy acts in: the task, through the latent transform unless primitive.

    A :class:`~torchrl.envs.RewardSum` is appended (``"episode_reward"`` for logs).
    ``stack_steps`` keeps each macro action's per-step observations (for relabelling).
    """
    base = make_task_env(
        cfg.env.name,
        num_envs=num_envs,
        seed=seed,
        device=cfg.device,
        max_episode_steps=cfg.env.max_episode_steps,
        sparse=cfg.env.sparse,
        time_penalty=float(getattr(cfg.env, "time_penalty", 0.0) or 0.0),
        **dict(getattr(cfg.env, "physics", None) or {}),
    )
    if cfg.action_space.kind == "primitive":
        return TransformedEnv(base, RewardSum())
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
    env = TransformedEnv(base, transform)
    env.append_transform(RewardSum())
    return env


def make_eval_env(cfg: Any, decoder: ActionSequenceDecoder | None) -> EnvBase:
    """The evaluation env: returns summed in primitive rewards, seeded ``seed + 10000``.

    One Fetch env (episodes one after another), or ``eval_episodes`` ContinuousWorld worlds.
    """
    num_envs = 1 if is_fetch(cfg.env.name) else cfg.eval_episodes
    return make_env(cfg, decoder, num_envs, int(cfg.seed) + 10_000, reward_mode="sum")


def make_agent(
    cfg: Any,
    env: EnvBase,
    decoder: ActionSequenceDecoder | None,
    run_dir: Path,
    precomputed_features: bool = False,
) -> SACAgent | PPOAgent:
    """``algo.name``'s agent for ``env``'s observations and actions.

    SAC's critics see what :func:`critic_input` resolves to; ``precomputed_features``: they
    read a replayed transition's ``"macro_features"`` (sub-macro relabelling). With
    ``algo.prior`` the policy is regularised toward :func:`make_prior`'s prior (a learned
    one comes from the artifact cache, where :func:`make_decoder` put it).
    """
    sizes = observation_sizes(env, policy_keys(cfg))
    action_spec = env.action_spec_unbatched
    smdp = bool(cfg.action_space.smdp)
    prior = None
    if prior_kind(cfg) != "none":
        # a prior not cached yet is fitted here: leave the run's random streams as they are
        with torch.random.fork_rng(devices=[]):
            np_state, py_state = np.random.get_state(), random.getstate()
            prior, _ = make_prior(cfg, decoder, obs_size=sizes["observation"])
            np.random.set_state(np_state)
            random.setstate(py_state)
    if cfg.algo.name != "sac":
        return make_ppo(sizes, action_spec, cfg.algo, smdp=smdp, prior=prior)
    critic = critic_input(cfg, decoder)
    return make_sac(
        sizes,
        action_spec,
        cfg.algo,
        smdp=smdp,
        scratch_dir=str(run_dir / "buffer"),
        macro_decoder=decoder if critic != "latent" else None,
        macro_only=critic == "macro",
        precomputed_features=precomputed_features,
        value_bounds=value_bounds(cfg),
        prior=prior,
    )


def make_update(
    cfg: Any,
    agent: SACAgent | PPOAgent,
    progress: dict[str, Any],
    demo_replay: DemoReplay | None = None,
) -> Update:
    """The agent's :data:`Update`; it counts its gradient updates in ``progress["updates"]``.

    SAC stores the transitions in its replay buffer, then, once past ``init_random_frames``
    and :data:`MIN_UPDATE_BATCH`, takes ``utd_ratio`` gradient steps per unit of
    ``algo.utd_basis`` (env steps, decisions or stored transitions; the fraction carried over
    in ``progress["update_carry"]``); the actor and alpha step on every ``algo.actor_every``-th
    of them only (the critics on all). ``demo_replay`` fills its share of every gradient
    batch (:func:`make_demo_replay`). With ``algo.prior_init_steps``, the first update is
    preceded by that many steps fitting the actor to the skill prior. PPO takes its epochs over
    the one on-policy batch (one update).
    """
    algo, device = cfg.algo, cfg.device

    def sample(buffer: ReplayBuffer, batch_size: int) -> TensorDictBase:
        if demo_replay is None:
            return buffer.sample(batch_size)
        return demo_replay.sample(buffer, batch_size)

    def sac_update(
        transitions: list[TensorDictBase], env_steps: int, decisions: int
    ) -> dict[str, float]:
        buffer = agent.buffer
        for part in transitions:
            buffer.extend(part)
        warm = progress["policy_steps"] >= algo.init_random_frames
        if not warm or len(buffer) < min(algo.batch_size, MIN_UPDATE_BATCH):
            return {}
        progress["update_carry"] += algo.utd_ratio * _utd_units(
            getattr(algo, "utd_basis", "env_steps"), env_steps, decisions, transitions
        )
        n_updates = int(progress["update_carry"])
        progress["update_carry"] -= n_updates
        stats: dict[str, float] = {}
        init_steps = int(getattr(algo, "prior_init_steps", 0) or 0)
        if init_steps and progress["updates"] == 0 and n_updates:
            # SPiRL's start: the policy begins as the prior (on the warm-up's states)
            batch_size = min(algo.batch_size, len(buffer))
            kl = agent.fit_actor_to_prior(lambda: buffer.sample(batch_size).to(device), init_steps)
            stats["prior_init_kl"] = kl
        actor_every = max(1, int(getattr(algo, "actor_every", 1)))
        for index in range(n_updates):
            # long macro actions give few transitions: sample what there is until the
            # buffer holds a full batch
            batch_size = min(algo.batch_size, len(buffer))
            # the update count is checkpointed, so a resumed run keeps the actor's phase
            update_actor = progress["updates"] % actor_every == 0
            step = agent.update(
                sample(buffer, batch_size).to(device),
                update_actor=update_actor,
                diagnostics=index == n_updates - 1,  # only the batch's last update is logged
            )
            stats = {**stats, **step}
            progress["updates"] += 1
        return {f"train/{k}": v for k, v in stats.items()}

    def ppo_update(
        transitions: list[TensorDictBase], env_steps: int, decisions: int
    ) -> dict[str, float]:
        (batch,) = transitions
        stats = agent.update(batch)
        progress["updates"] += 1
        return {f"train/{k}": v for k, v in stats.items()}

    return sac_update if isinstance(agent, SACAgent) else ppo_update


UTD_BASES = ("env_steps", "decisions", "transitions")


def _utd_units(basis: str, env_steps: int, decisions: int, transitions: list) -> int:
    """How many units of ``algo.utd_basis`` a collected batch brought.

    Examples:
        >>> _utd_units("decisions", env_steps=40, decisions=8, transitions=[])
        8
    """
    if basis == "env_steps":
        return env_steps
    if basis == "decisions":
        return decisions
    if basis == "transitions":
        return sum(int(part.shape[0]) for part in transitions)
    raise ValueError(f"algo.utd_basis={basis!r} is not one of {UTD_BASES}")


def make_collector(cfg: Any, env: EnvBase, policy: Callable, progress: dict[str, Any]) -> Collector:
    """A collector of ``frames_per_batch`` policy steps (a multiple of ``env.num_envs``).

    SAC's first ``init_random_frames`` policy steps (those not yet taken, rounded up to whole
    batches) are random actions. A resumed run starts fresh episodes from a seed that
    depends on the progress made (``seed + 7919 * iteration``).
    """
    n_envs = max(1, int(cfg.env.num_envs))
    frames = max(n_envs, (int(cfg.algo.frames_per_batch) // n_envs) * n_envs)
    init_random = 0
    if cfg.algo.name == "sac":
        init_random = max(0, int(cfg.algo.init_random_frames) - progress["policy_steps"])
        init_random = (init_random + frames - 1) // frames * frames
    env.set_seed(int(cfg.seed) + 7919 * int(progress["iteration"]))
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
def new_progress() -> dict[str, Any]:
    """A run's counters before its first step (saved as the checkpoint's ``"state"``)."""
    return {
        "env_steps": 0,
        "policy_steps": 0,
        "updates": 0,
        "episodes": 0,
        "iteration": 0,
        "wall_time": 0.0,
        "resumed": 0,
        "update_carry": 0.0,
    }


@dataclass
class RunParts:
    """Everything one training run is made of: its built components and its progress.

    ``progress`` (the counters, see :func:`new_progress`), ``history`` (one row per
    evaluation) and ``wandb_id`` change as the run goes and are checkpointed with the
    agent's weights, the replay buffer and the relabelling draws
    (:mod:`easrl.train.checkpointing`).

    Examples:
        >>> import tempfile
        >>> from easrl.config import PPOConfig, TrainConfig, EnvConfig, ActionSpaceConfig
        >>> cfg = TrainConfig(env=EnvConfig(name="ContinuousWorld-DownOnly",
        ...     goal_conditioned=False), algo=PPOConfig(hidden=[8]),
        ...     action_space=ActionSpaceConfig(name="primitive", kind="primitive"))
        >>> run = make_run(cfg, tempfile.mkdtemp())
        >>> run.replay is None, run.progress["env_steps"], run.history
        (True, 0, [])
    """

    cfg: Any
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
    progress: dict[str, Any] = field(default_factory=new_progress)
    history: list[dict[str, float]] = field(default_factory=list)
    wandb_id: str | None = None
    demo_replay: DemoReplay | None = None


def make_run(
    cfg: Any,
    run_dir: str | os.PathLike,
    decoder: ActionSequenceDecoder | None = None,
    decoder_info: dict[str, Any] | None = None,
) -> RunParts:
    """Seed, then build one run's components in the order that fixes its random streams.

    Args:
        cfg: a :class:`~easrl.config.TrainConfig`-shaped config.
        run_dir: the run's folder (created; logs, ``checkpoint.pt``, ``metrics.json``).
        decoder: the decoder of a non-primitive action space (:func:`make_decoder`); its
            ``min_length`` is set here (:func:`apply_min_macro_length`).
        decoder_info: where it came from (recorded in the checkpoint and the summary).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(int(cfg.threads))
    seed_everything(int(cfg.seed))
    apply_min_macro_length(cfg, decoder)
    relabel = make_relabel(cfg, decoder)
    stack_steps = relabel.needs_step_stacks and decoder is not None
    env = make_env(cfg, decoder, int(cfg.env.num_envs), int(cfg.seed), stack_steps=stack_steps)
    eval_env = make_eval_env(cfg, decoder)
    agent = make_agent(cfg, env, decoder, run_dir, relabel.sub_macro is not None)
    obs_size = observation_sizes(env, ["observation"])["observation"]
    demo_replay = make_demo_replay(cfg, decoder, obs_size)
    progress = new_progress()
    return RunParts(
        cfg=cfg,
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
