"""Hydra registration of :class:`~easrl.transform.LatentActionTransform` for TorchRL's configs.

Importing this module stores :class:`LatentActionTransformConfig` in Hydra's
``ConfigStore`` as ``latent_action`` in group ``transform`` -- the group TorchRL's config
system (:mod:`torchrl.trainers.algorithms.configs`) uses for its own transforms -- so a
TorchRL Hydra project picks it up with one ``defaults:`` line::

    # config.yaml
    defaults:
      - env@env: transformed_env
      - env@env.base_env: gym
      - transform@env.transform: latent_action
      - _self_
    env:
      base_env: {env_name: FetchReach-v4}
      transform: {checkpoint: artifacts/decoder.pt, stack_steps: true}

and ``hydra.utils.instantiate(cfg.env)`` builds the transformed env (the checkpoint's
action spec is checked against the env's when the transform is attached).

This is the only easrl module that imports Hydra; :mod:`easrl.transform` itself does not.

Examples:
    >>> import tempfile, torch
    >>> from hydra.utils import instantiate
    >>> from easrl.decoders import RawChunkDecoder, save_decoder
    >>> from easrl.transform_config import LatentActionTransformConfig
    >>> path = tempfile.mkdtemp() + "/decoder.pt"
    >>> save_decoder(RawChunkDecoder(action_dim=2, chunk_length=4), path)
    >>> t = instantiate(LatentActionTransformConfig(checkpoint=path, gamma=0.9))
    >>> type(t).__name__, t.gamma, t.decoder.max_length
    ('LatentActionTransform', 0.9, 4)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING
from torchrl.trainers.algorithms.configs.transforms import TransformConfig

from easrl.transform import LatentActionTransform

__all__ = [
    "LatentActionTransformConfig",
    "make_latent_action_transform",
    "register_configs",
]


def make_latent_action_transform(
    checkpoint: str,
    decoder_device: str = "cpu",
    action_key: Any = None,
    stack_keys: list[Any] | None = None,
    **kwargs: Any,
) -> LatentActionTransform:
    """Builder used as the config's ``_target_``: ``LatentActionTransform.from_checkpoint``.

    Hydra lists become nested keys (``[agents, action]`` -> ``("agents", "action")``).
    """
    from torchrl.trainers.algorithms.configs.common import _normalize_hydra_key

    if action_key is not None:
        action_key = _normalize_hydra_key(action_key)
    if stack_keys is not None:
        stack_keys = [_normalize_hydra_key(k) for k in stack_keys]
    for name in ("latent_key",):
        if name in kwargs:
            kwargs[name] = _normalize_hydra_key(kwargs[name])
    return LatentActionTransform.from_checkpoint(
        str(checkpoint),
        decoder_device=decoder_device,
        action_key=action_key,
        stack_keys=stack_keys,
        **kwargs,
    )


@dataclass
class LatentActionTransformConfig(TransformConfig):
    """Configuration of :class:`~easrl.transform.LatentActionTransform` (from a checkpoint).

    Fields mirror the transform's keyword arguments; ``checkpoint`` is the decoder file
    (``easrl.decoders.base.save_decoder``), ``decoder_device`` where the decoder lives and
    ``min_length`` the shortest executed macro action (the decoder's ``min_length``);
    ``compile=true`` runs the decode path through ``torch.compile``.

    Batched envs need one transform (and one base env) per worker. TorchRL's
    ``env/batched_env`` instantiates its ``create_env_fn`` (a ``transformed_env``) once:

    * ``batched_env_type: parallel`` or ``serial`` works: each worker gets its own copy of
      that env and its transform (tests/test_transform_batched.py);
    * ``create_env_fn: {_partial_: true, ...}`` does not: Hydra builds the nested
      ``transform`` once and every call reuses it, which fails with "already attached to an
      env" (TorchRL's ``StepCounter`` fails the same way, with "parent of transform ...
      already set"). Leave ``_partial_`` out.

    In Python, give the batched env a factory that builds env and transform per call::

        def make_env():
            return TransformedEnv(GymEnv("FetchReach-v4"),
                                  LatentActionTransform.from_checkpoint("decoder.pt"))
        env = ParallelEnv(4, make_env)  # or SerialEnv(4, make_env)

    (a module-level function or ``functools.partial`` for ``ParallelEnv``).

    Examples:
        >>> import tempfile
        >>> from hydra.utils import instantiate
        >>> from easrl.decoders import ActionRepeatDecoder, save_decoder
        >>> from easrl.transform_config import LatentActionTransformConfig
        >>> path = tempfile.mkdtemp() + "/repeat.pt"
        >>> save_decoder(ActionRepeatDecoder(action_dim=4, max_repeat=8), path)
        >>> t = instantiate(LatentActionTransformConfig(checkpoint=path, latent_low=-1.0,
        ...                                             latent_high=1.0))
        >>> t.decoder.latent_dim, t.decoder.max_length
        (5, 8)
    """

    checkpoint: str = MISSING
    decoder_device: str = "cpu"
    latent_low: float = -3.0
    latent_high: float = 3.0
    reward_mode: str = "sum"
    gamma: float = 0.99
    out_of_bounds: str = "clip"
    stack_steps: bool = False
    stack_keys: Any = None
    latent_key: Any = "action"
    action_key: Any = None
    execution: str = "auto"
    check_bounds: bool = True
    min_length: int = 1
    compile: bool = False
    _target_: str = "easrl.transform_config.make_latent_action_transform"

    def __post_init__(self) -> None:
        """Post-initialization hook (TorchRL's config base class requires one)."""
        super().__post_init__()


def register_configs(cs: ConfigStore | None = None) -> None:
    """Store the config as ``transform/latent_action`` (done on import; idempotent)."""
    cs = ConfigStore.instance() if cs is None else cs
    cs.store(group="transform", name="latent_action", node=LatentActionTransformConfig)


register_configs()
