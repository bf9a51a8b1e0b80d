"""Semi-MDP value targets: bootstrap a macro transition of ``k`` primitive steps with ``gamma**k``.

One policy step through :class:`~easrl.transform.LatentActionTransform` executes ``k``
primitive steps (``("next", "chunk_length")``). The principled target is
``R + gamma**k * V(s')`` with ``R = sum_j gamma**j r_j`` (``reward_mode="discounted"``).

TorchRL's value estimators (TD0, TD(lambda), GAE) already support this: when the sample
holds the key ``tensor_keys.steps_to_next_obs`` they raise ``gamma`` to that power, per
sample (the same path :class:`torchrl.data.MultiStep` uses). So SMDP targets need no custom
estimator: point that key at ``("next", "chunk_length")``. With ``enabled=False`` the key
points at a name nothing writes, and the estimator falls back to a constant ``gamma`` per
policy step, so the two can be compared on the same data. (``gamma**k`` equals the
transform's ``("next", "chunk_discount")`` when the transform uses the same ``gamma``.)

Examples:
    >>> import torch
    >>> from tensordict import TensorDict
    >>> from torchrl.objectives.value import TD0Estimator
    >>> from easrl.agents.smdp import use_smdp_discount
    >>> est = TD0Estimator(gamma=0.5, value_network=None)
    >>> _ = use_smdp_discount(est)
    >>> td = TensorDict({("next", "reward"): torch.ones(2, 1),
    ...                  ("next", "done"): torch.zeros(2, 1, dtype=torch.bool),
    ...                  ("next", "terminated"): torch.zeros(2, 1, dtype=torch.bool),
    ...                  ("next", "chunk_length"): torch.tensor([[1], [3]])}, [2])
    >>> est.value_estimate(td, next_value=torch.ones(2, 1)).flatten().tolist()
    [1.5, 1.125]
"""

from __future__ import annotations

import torch
from torch import Tensor
from torchrl.objectives.value import ValueEstimatorBase

CHUNK_LENGTH_KEY = ("next", "chunk_length")
# a key no env writes: the estimator then finds no step count and uses a constant gamma
_CONSTANT_GAMMA_KEY = "_easrl_constant_gamma"


def use_smdp_discount(estimator: ValueEstimatorBase, enabled: bool = True) -> ValueEstimatorBase:
    """Make ``estimator`` bootstrap with ``gamma ** chunk_length`` (or constant gamma)."""
    estimator.set_keys(steps_to_next_obs=CHUNK_LENGTH_KEY if enabled else _CONSTANT_GAMMA_KEY)
    return estimator


def smdp_td0_target(
    reward: Tensor, next_value: Tensor, chunk_length: Tensor, terminated: Tensor, gamma: float
) -> Tensor:
    """The SMDP TD(0) target ``r + gamma**k * V(s') * (1 - terminated)`` (a reference).

    Examples:
        >>> import torch
        >>> smdp_td0_target(torch.ones(1), torch.ones(1), torch.tensor([2]),
        ...                 torch.zeros(1, dtype=torch.bool), 0.5).tolist()
        [1.25]
    """
    discount = torch.as_tensor(gamma, dtype=reward.dtype) ** chunk_length.to(reward.dtype)
    return reward + discount * next_value * (~terminated).to(reward.dtype)


def smdp_gae(
    reward: Tensor,
    value: Tensor,
    next_value: Tensor,
    chunk_length: Tensor,
    done: Tensor,
    terminated: Tensor,
    gamma: float,
    lmbda: float,
) -> tuple[Tensor, Tensor]:
    """Reference SMDP GAE over one trajectory ``[T, 1]`` (a plain loop, for tests).

    ``delta_t = r_t + g_t V(s_{t+1}) (1 - term_t) - V(s_t)``,
    ``A_t = delta_t + g_t * lmbda * (1 - done_t) * A_{t+1}``, ``g_t = gamma ** k_t``.

    Returns ``(advantage, value_target)``.
    """
    T = reward.shape[0]
    adv = torch.zeros_like(reward)
    g = torch.as_tensor(gamma, dtype=reward.dtype) ** chunk_length.to(reward.dtype)
    running = torch.zeros_like(reward[0])
    for t in reversed(range(T)):
        not_term = (~terminated[t]).to(reward.dtype)
        not_done = (~done[t]).to(reward.dtype)
        delta = reward[t] + g[t] * next_value[t] * not_term - value[t]
        running = delta + g[t] * lmbda * not_done * running
        adv[t] = running
    return adv, adv + value
