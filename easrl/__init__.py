"""easrl: reinforcement learning in a learned latent space of action sequences (EASRL).

The data flow is one-way::

    demonstrations -> segmentation -> macro actions -> FAVAE decoder -> LatentActionTransform

Other TorchRL projects usually need only :class:`easrl.transform.LatentActionTransform`
and a decoder checkpoint.
"""

__version__ = "0.1.0"
