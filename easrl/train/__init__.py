"""Training: the loop, one builder per component, checkpoints, loggers and evaluation.

``scripts/train.py`` calls :func:`easrl.train.run.run_from_config`; the loop itself reads top
to bottom in :mod:`easrl.train.loop`. :mod:`easrl.train.choices` resolves a config's choices
once; :mod:`easrl.train.builders` (with :mod:`~easrl.train.decoder_builder` and
:mod:`~easrl.train.demo_builders`) builds the parts; :mod:`easrl.train.progress` counts.
"""
