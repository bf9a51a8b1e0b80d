"""The run's parts made of demonstrations: the skill prior and the demo replay.

Demos not cached yet are collected off the run's random streams
(:func:`random_streams_kept`), so a run draws the same numbers whether its demos, decoder
or prior were cached or not.

Examples:
    >>> import torch
    >>> _ = torch.manual_seed(0)
    >>> with random_streams_kept():
    ...     _ = torch.rand(3)  # drawn off the run's stream
    >>> after = torch.rand(1)
    >>> _ = torch.manual_seed(0)
    >>> bool(torch.rand(1) == after)
    True
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from easrl.agents.demo_replay import DemoReplay, demo_transitions
from easrl.config import TrainConfig, to_plain
from easrl.decoders.base import ActionSequenceDecoder
from easrl.decoders.skill_prior import LearnedPrior, StandardNormalPrior
from easrl.demos.dataset import DemoDataset
from easrl.envs import make_env as make_task_env
from easrl.train.choices import RunChoices, goal_reward_fn


@contextmanager
def random_streams_kept() -> Iterator[None]:
    """Run the block off torch's, NumPy's and Python's global random streams."""
    with torch.random.fork_rng(devices=[]):
        np_state, py_state = np.random.get_state(), random.getstate()
        try:
            yield
        finally:
            np.random.set_state(np_state)
            random.setstate(py_state)


def observation_size_of(cfg: TrainConfig) -> int:
    """The task's ``"observation"`` feature size (from a probe env)."""
    probe = make_task_env(cfg.env.name, max_episode_steps=cfg.env.max_episode_steps)
    size = int(probe.observation_spec["observation"].shape[-1])
    probe.close()
    return size


def run_demos(
    cfg: TrainConfig, env_name: str, progress: bool | None = None
) -> tuple[DemoDataset, Path]:
    """``(demos, folder)`` of ``env_name`` (``cfg.demos``' count and seed; cached), drawn off
    the run's random streams (``progress``: a bar while collecting; ``None``: ``cfg.progress``)."""
    from easrl.decoders.build import ensure_demos

    with random_streams_kept():  # demos not cached yet leave the run's streams
        return ensure_demos(
            env_name,
            int(cfg.demos.n_episodes),
            int(cfg.demos.seed),
            cfg.artifacts_dir,
            progress=bool(cfg.progress if progress is None else progress),
        )


def check_prior_fits_env(cfg: TrainConfig, progress: bool = False) -> None:
    """Refuse ``algo.prior.kind=learned`` when the demos' observations differ from the task's.

    Collects (or reuses) the demos, so it runs before the decoder is fitted.
    """
    from easrl.decoders.build import check_prior_observations, demo_observation_size

    demo_env = RunChoices.resolve(cfg).demo_env
    demos, _ = run_demos(cfg, demo_env, progress)
    check_prior_observations(
        demo_observation_size(demos), observation_size_of(cfg), demo_env, cfg.env.name
    )


def make_prior(
    cfg: TrainConfig,
    decoder: ActionSequenceDecoder | None,
    obs_size: int | None = None,
    progress: bool = False,
) -> tuple[StandardNormalPrior | LearnedPrior | None, dict[str, Any]]:
    """The skill prior ``algo.prior`` asks for (``None`` for ``"none"``) and its record.

    ``"standard"`` is ``N(0, I)`` over the decoder's latents; ``"learned"`` is fitted on
    ``algo.demos.env``'s demos (``None``: the decoder's own, ``env.demo_env``) once and
    cached (:func:`easrl.decoders.build.ensure_prior`; a second call loads the cached
    file). ``obs_size``: the env's ``"observation"`` size (read from a probe env when not
    given), checked against the demos'.
    """
    kind = str(cfg.algo.prior.kind)
    if kind == "none":
        return None, {"kind": "none"}
    if decoder is None:
        raise ValueError(
            f"algo.prior.kind={kind} is a prior over a decoder's latents and this run has no "
            "decoder (action_space=primitive); use algo.prior.kind=none"
        )
    if kind == "standard":
        from easrl.decoders.skill_prior import StandardNormalPrior

        return StandardNormalPrior(decoder.latent_dim), {"kind": "standard"}
    if kind != "learned":
        raise ValueError(
            f"algo.prior.kind={kind!r} is unknown; pick one of none, standard, learned"
        )
    from easrl.decoders.build import ensure_prior

    segmentation = (to_plain(cfg.decoder) or {}).get("segmentation") if cfg.decoder else None
    prior, info = ensure_prior(
        decoder,
        RunChoices.resolve(cfg).demo_env,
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
    cfg: TrainConfig, decoder: ActionSequenceDecoder | None, obs_size: int
) -> DemoReplay | None:
    """The demo transitions ``algo.demos.fraction`` mixes into SAC's batches (``None``: off).

    The windows of ``algo.demos.env``'s demos (``None``: ``env.demo_env``'s, the decoder's own;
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
    choices = RunChoices.resolve(cfg)
    fraction = choices.demo_fraction
    if fraction == 0.0:
        return None
    from easrl.decoders.build import demo_observation_size
    from easrl.errors import SpecMismatchError

    demo_env = choices.demo_env
    demos, demo_path = run_demos(cfg, demo_env)
    size = demo_observation_size(demos)
    if size != int(obs_size):
        raise SpecMismatchError(
            f"algo.demos.fraction: the demos of {demo_env} have {size}-d observations but "
            f"{cfg.env.name} gives {obs_size}-d ones; set algo.demos.env={cfg.env.name} (its "
            "own demos), or algo.demos.fraction=0"
        )
    segment_lengths = latent_dim = None
    max_length = 1
    if decoder is not None:
        if choices.critic_input != "macro" or not choices.sub_macro_samples:
            raise SpecMismatchError(
                "algo.demos.fraction replays demo action sequences, which have no latent: the "
                "critics must read macro features only; set algo.critic.input=macro and "
                "algo.critic.sub_macro_samples > 0, or algo.demos.fraction=0"
            )
        if demo_env == cfg.env.demo_env:
            own, own_path = demos, demo_path
        else:  # the decoder's own demos, for its segments' lengths
            own, own_path = run_demos(cfg, cfg.env.demo_env)
        segment_lengths = _segment_lengths(decoder, own, own_path)
        max_length, latent_dim = int(decoder.max_length), int(decoder.latent_dim)
    transitions = demo_transitions(
        demos.td,
        goal_reward_fn(cfg.env.name, cfg.env.sparse),
        segment_lengths,
        max_length,
        latent_dim,
        windows_per_step=int(cfg.algo.demos.windows),
        her_k=int(cfg.her_k) if choices.her else 0,
        gamma=float(cfg.algo.gamma),
        reward_mode=cfg.action_space.reward_mode,
        generator=torch.Generator().manual_seed(int(cfg.seed) + 3),
        # behaviour cloning of the steps a macro runs needs the demo's own next actions
        continuation=decoder is not None and choices.bc_on_demo_steps,
    )
    return DemoReplay(transitions, fraction)


def _segment_lengths(decoder: ActionSequenceDecoder, demos: DemoDataset, path: Path) -> list[int]:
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
