"""The allowed values of every string option of the training config, and :func:`choice`.

Each ``Literal`` sits beside the fields that take it (:mod:`easrl.config`,
:mod:`easrl.algo_config`); :func:`easrl.config_validation.check_choices` checks them all.

Examples:
    >>> PRIOR_KINDS
    ('none', 'standard', 'learned')
"""

from __future__ import annotations

from dataclasses import field
from typing import Any, Literal, get_args

# -- the allowed values of every string option, beside the fields that take them ----------
ActionSpaceKind = Literal[
    "latent",  # EASRL: the FAVAE decoder (decoder group)
    "primitive",  # plain RL on primitive actions, no transform
    "action_repeat",  # FiGAR-like: easrl.decoders.base.ActionRepeatDecoder
    "raw_chunk",  # fixed-length chunks of raw actions: easrl.decoders.base.RawChunkDecoder
    "segment_library",  # memorised demo segments (a baseline decoder)
    "vae",  # plain VAE over macro actions (a baseline decoder)
    "fixed_vae",  # fixed-length, SPiRL-style VAE (a baseline decoder)
]
RewardMode = Literal["discounted", "sum"]
PriorKind = Literal["none", "standard", "learned"]
KLSpace = Literal["box", "pre_tanh"]
CriticInput = Literal["auto", "latent", "latent+macro", "macro"]
UTDBasis = Literal["env_steps", "decisions", "transitions"]
AdamImplementation = Literal["default", "foreach", "fused"]
BCTarget = Literal["window", "steps"]
WandbMode = Literal["offline", "online", "disabled"]

ACTION_SPACE_KINDS: tuple[str, ...] = get_args(ActionSpaceKind)
LEARNED_KINDS = ("latent", "segment_library", "vae", "fixed_vae")
REWARD_MODES: tuple[str, ...] = get_args(RewardMode)
PRIOR_KINDS: tuple[str, ...] = get_args(PriorKind)
KL_SPACES: tuple[str, ...] = get_args(KLSpace)
CRITIC_INPUTS: tuple[str, ...] = get_args(CriticInput)
UTD_BASES: tuple[str, ...] = get_args(UTDBasis)
ADAM_IMPLEMENTATIONS: tuple[str, ...] = get_args(AdamImplementation)
BC_TARGETS: tuple[str, ...] = get_args(BCTarget)
"""What a latent policy's decoded macro is cloned toward (``algo.demos.bc_target``,
:mod:`easrl.agents.demo_bc`)."""
WANDB_MODES: tuple[str, ...] = get_args(WandbMode)


def choice(default: str, allowed: Any) -> Any:
    """A string field whose values are those of the ``Literal`` ``allowed``.

    OmegaConf types a field as ``str`` (it has no ``Literal``); the allowed values ride in
    the field's metadata and :func:`easrl.config_validation.check_choices` checks them all,
    in one place.

    Examples:
        >>> from dataclasses import dataclass, fields
        >>> @dataclass
        ... class Example:
        ...     kind: str = choice("box", KLSpace)
        >>> fields(Example)[0].metadata["choices"]
        ('box', 'pre_tanh')
    """
    return field(default=default, metadata={"choices": get_args(allowed)})
