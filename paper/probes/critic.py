"""What a trained macro critic thinks of macro length: Q against the executed length.

EASRL-SAC's macro critic (``algo.critic.input=macro``) scores a latent by what its decoded
macro action does: the summed actions and the relative length ``k / L``
(:class:`~easrl.agents.networks.MacroFeatures`). :func:`critic_length_profile` holds the
summed actions fixed and sweeps ``k``, so it shows how much the critic alone rewards short
or long macro actions in the states it was trained on. Under a sparse -1/0 reward, Q
values above 0 are impossible; a critic that overestimates its bootstrap favours short
macro actions (a length-``k`` macro pays its own cost in full and weights the bootstrap by
``gamma**k``), and the actor follows it to the decoder's shortest macros.

``python paper/scripts/critic_probe.py <run folder>`` prints the profile of a run's checkpoint.

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl.data import Bounded
    >>> from easrl.agents.sac import make_sac
    >>> from easrl.config import SACConfig, SACCriticConfig
    >>> from easrl.decoders.simple import ActionRepeatDecoder
    >>> agent = make_sac({"observation": 4}, Bounded(-3.0, 3.0, shape=(3,)),
    ...     SACConfig(hidden=[8], critic=SACCriticConfig(q_init=-20.0)),
    ...     macro_decoder=ActionRepeatDecoder(2, 4), macro_only=True, precomputed_features=True)
    >>> states = TensorDict({"observation": torch.zeros(5, 4)}, [5])
    >>> profile = critic_length_profile(agent.loss, states, action_dim=2, max_length=4,
    ...     lengths=(1, 4))
    >>> sorted(profile), all(-21 < q < -19 for q in profile.values())
    ([1, 4], True)
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase

from easrl.agents.sub_macro import MACRO_FEATURES_KEY

__all__ = ["critic_length_profile"]


def critic_length_profile(
    loss: torch.nn.Module,
    states: TensorDictBase,
    action_dim: int,
    max_length: int,
    lengths: Sequence[int] = (1, 2, 4, 8, 15, 25),
    summed_action: Sequence[float] | None = None,
) -> dict[int, float]:
    """Mean over ``states`` of the critics' minimum Q for a macro of each length.

    Args:
        loss: the run's SAC loss (``trainer.agent.loss``), whose critics read the macro
            features from ``"macro_features"`` (``algo.critic.input=macro`` with sub-macro
            samples, the Fetch preset).
        states: observations (the critics' observation keys), e.g. replayed transitions.
        action_dim: env action size.
        max_length: the decoder's ``max_length`` (``L`` in the feature ``k / L``).
        lengths: the executed lengths ``k`` to score (1..``max_length``).
        summed_action: the macro's summed actions, held fixed (default zeros: a macro that
            commands no net displacement).

    Returns:
        ``{k: Q}``, the minimum over the critics (what the actor maximises), averaged.
    """
    qnet = loss.qvalue_network
    if MACRO_FEATURES_KEY not in qnet.in_keys:
        raise ValueError(
            "critic_length_profile needs a critic that scores macro features "
            f"({MACRO_FEATURES_KEY!r} in its inputs: algo.critic.input=macro with "
            f"algo.critic.sub_macro_samples > 0); this one reads {qnet.in_keys}"
        )
    bad = [k for k in lengths if not 1 <= int(k) <= int(max_length)]
    if bad:
        raise ValueError(f"lengths must lie in 1..{max_length} (the decoder's), got {bad}")
    n = states.shape[0]
    summed = torch.zeros(action_dim) if summed_action is None else torch.tensor(summed_action)
    if summed.shape != (action_dim,):
        raise ValueError(f"summed_action must have {action_dim} entries, got {summed.shape}")
    latent_dim = int(loss.actor_network.spec["action"].shape[-1])
    batch = states.select(*[key for key in qnet.in_keys if key in states.keys()]).clone()
    batch["action"] = torch.zeros(n, latent_dim)  # ignored: the features stand for it
    profile: dict[int, float] = {}
    with torch.no_grad():
        for k in lengths:
            length = torch.tensor([k / max_length], dtype=summed.dtype)
            batch[MACRO_FEATURES_KEY] = torch.cat([summed, length]).float().expand(n, -1)
            scores = []
            for params in loss.qvalue_network_params.unbind(0):
                with params.to_module(qnet):
                    scores.append(qnet(batch)["state_action_value"].clone())
            profile[int(k)] = float(torch.stack(scores).min(0).values.mean())
    return profile
