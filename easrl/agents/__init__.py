"""Agents built from TorchRL parts, one job per module.

* :mod:`easrl.agents.networks`: actors / critics (goal-relative inputs on Fetch).
* :mod:`easrl.agents.sac`: SACLoss + TD(0) with ``gamma**k`` + replay buffer.
* :mod:`easrl.agents.ppo`: ClipPPOLoss + GAE with ``gamma**k``.
* :mod:`easrl.agents.smdp`: semi-MDP discounting through TorchRL's ``steps_to_next_obs``.
* :mod:`easrl.agents.her`: hindsight relabelling of macro transitions.
* :mod:`easrl.agents.sub_macro`: pieces of executed macro actions as critic transitions.
* :mod:`easrl.agents.relabel`: what a learner stores of a batch (HER, then sub-macro pieces).
* :mod:`easrl.agents.sac_schedule`: SAC's update schedule (warm-up, update ratio, actor delay).
* :mod:`easrl.agents.prior_kl`: the KL of a policy to a skill prior.

Examples:
    >>> from easrl.agents import make_sac, make_ppo
    >>> callable(make_sac) and callable(make_ppo)
    True
"""

from easrl.agents.her import EpisodeSplitter, HindsightRelabeller
from easrl.agents.ppo import PPOAgent, make_ppo
from easrl.agents.relabel import KeepBatch, ReplayRelabelling
from easrl.agents.sac import SACAgent, make_replay_buffer, make_sac
from easrl.agents.smdp import use_smdp_discount

__all__ = [
    "EpisodeSplitter",
    "HindsightRelabeller",
    "KeepBatch",
    "PPOAgent",
    "ReplayRelabelling",
    "SACAgent",
    "make_ppo",
    "make_replay_buffer",
    "make_sac",
    "use_smdp_discount",
]
