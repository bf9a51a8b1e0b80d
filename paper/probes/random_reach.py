"""How often an untrained policy reaches the goal of each search-ladder level: uniform
random primitive actions, and latents drawn as the initial latent policy draws them
(``z = high * tanh(eps)``, ``eps ~ N(0, I)``) through the level's decoder.

A level needs search where the random primitive policy almost never finds the goal; the
latent column says how much of that search the decoder's macro actions do by themselves.

Examples:
    >>> import torch
    >>> first_episode_reached(torch.tensor([[False, True], [False, False]]),
    ...     torch.tensor([[False, True], [True, False]]))
    [1.0, 0.0]
"""

from __future__ import annotations

from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from tensordict import TensorDictBase

__all__ = ["first_episode_reached", "random_reach", "ladder_random_reach"]

CONF = Path(__file__).resolve().parents[2] / "conf"


def first_episode_reached(terminated: torch.Tensor, done: torch.Tensor) -> list[float]:
    """Per world (rows ``[N, T]`` of per-step flags), 1.0 where its first episode ended by
    reaching the goal (terminated at the step it first was done), else 0.0."""
    first_done = done.float().argmax(dim=1)
    ever_done = done.any(dim=1)
    hit = terminated.gather(1, first_done[:, None]).squeeze(1) & ever_done
    return hit.float().tolist()


def random_reach(cfg, worlds: int = 1000, seed: int = 0) -> float:
    """The share of ``worlds`` first episodes a random policy ends at the goal, in the env
    of train config ``cfg`` (``action_space=primitive``: uniform actions; a learned action
    space: ``z = high * tanh(N(0, I))`` through its decoder)."""
    from easrl.train.builders import make_env
    from easrl.train.decoder_builder import action_space_of, make_decoder

    decoder = None
    if cfg.action_space.kind != "primitive":
        decoder = make_decoder(cfg, *action_space_of(cfg), progress=False)[0]
    env = make_env(cfg, decoder, num_envs=worlds, seed=seed)
    gen = torch.Generator().manual_seed(seed)
    spec = env.action_spec
    td: TensorDictBase = env.reset()
    terminated, done = [], []
    for _ in range(int(cfg.env.max_episode_steps)):
        if decoder is None:
            action = torch.rand(spec.shape, generator=gen) * 2 - 1
        else:
            action = spec.space.high * torch.tanh(torch.randn(spec.shape, generator=gen))
        td["action"] = action
        out = env.step(td)
        terminated.append(out["next", "terminated"].reshape(worlds))
        done.append(out["next", "done"].reshape(worlds))
        if torch.stack(done).any(0).all():
            break
        td = env.step_mdp(out)
    reached = first_episode_reached(torch.stack(terminated, 1), torch.stack(done, 1))
    return sum(reached) / worlds


def ladder_random_reach(
    levels: list[int], spaces: tuple[str, ...] = ("primitive", "latent"), worlds: int = 1000
) -> dict[int, dict[str, float]]:
    """:func:`random_reach` at each ladder level (``experiment=search_ladder``) for each
    action space."""
    from hydra.core.global_hydra import GlobalHydra

    from easrl.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()  # a calling Hydra app has its config already
    out: dict[int, dict[str, float]] = {}
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for level in levels:
            out[level] = {}
            for space in spaces:
                cfg = compose(
                    config_name="config",
                    overrides=[
                        "experiment=search_ladder",
                        f"env=ContinuousWorld-Ladder{level}",
                        f"action_space={space}",
                        "progress=false",
                    ],
                )
                out[level][space] = random_reach(cfg, worlds=worlds)
    return out
