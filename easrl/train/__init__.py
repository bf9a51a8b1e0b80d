"""Training: the loop, one builder per component, checkpoints, loggers and evaluation.

``scripts/train.py`` calls :func:`easrl.train.run.run_from_config`; the loop itself reads top
to bottom in :mod:`easrl.train.loop`.
"""
