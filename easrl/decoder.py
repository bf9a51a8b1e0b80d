"""The decoder interface under its first import path (kept for existing users).

New code imports from :mod:`easrl.decoders`; this module only hands those names on.

Examples:
    >>> from easrl.decoder import load_decoder
    >>> from easrl.decoders import load_decoder as same
    >>> load_decoder is same
    True
"""

from easrl.decoders import *  # noqa: F403  (the same names, under the first path)
from easrl.decoders import __all__  # noqa: F401
