"""The decoder interface under its first import path (kept for existing users).

New code imports from :mod:`easrl.decoders`; this module only hands those names on.

Examples:
    >>> from easrl.decoder import load_decoder
    >>> from easrl.decoders import load_decoder as same
    >>> load_decoder is same
    True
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
