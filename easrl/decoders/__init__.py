"""Decoders: latent action ``z`` -> macro action (actions and length).

* :mod:`easrl.decoders.base`: the interface, the registry and the checkpoint format
  (:func:`save_decoder` / :func:`load_decoder`).
* :mod:`easrl.decoders.simple`: non-learned decoders (raw chunks, action repeat, constant).
* :mod:`easrl.decoders.favae`: FAVAE, the paper's ladder VAE over macro actions (its network
  and loss: :mod:`easrl.decoders.favae_model`).
* :mod:`easrl.decoders.skill_prior`: skill priors ``p(z | s)`` over a decoder's latents.
* :mod:`easrl.decoders.baselines`: the comparison models (vae, fixed_vae, segment_library).
* :mod:`easrl.decoders.build`: demos -> segmentation -> fitted decoder, cached.

Examples:
    >>> import torch
    >>> from easrl.decoders import RawChunkDecoder, load_decoder, save_decoder
    >>> dec = RawChunkDecoder(action_dim=2, chunk_length=3)
    >>> actions, length = dec.decode(torch.zeros(4, dec.latent_dim))
    >>> actions.shape, length.tolist()
    (torch.Size([4, 3, 2]), [3, 3, 3, 3])
"""

from easrl.decoders.base import ActionSequenceDecoder, load_decoder, register_decoder, save_decoder
from easrl.decoders.simple import ActionRepeatDecoder, ConstantChunkDecoder, RawChunkDecoder

__all__ = [
    "ActionRepeatDecoder",
    "ActionSequenceDecoder",
    "ConstantChunkDecoder",
    "RawChunkDecoder",
    "load_decoder",
    "register_decoder",
    "save_decoder",
]
