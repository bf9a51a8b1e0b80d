"""Demonstrations and what is cut from them.

* :mod:`easrl.demos.dataset`: collecting demos from an env's scripted expert.
* :mod:`easrl.demos.storage`: :class:`~easrl.demos.storage.DemoDataset` and its folder format
  (:mod:`easrl.demos.memmap`: reading it without pickle).
* :mod:`easrl.demos.loaders`: users' own demo files (``.npz``, ``.pt``, HDF5), checked.
* :mod:`easrl.demos.segmentation`: unsupervised segmentation (the paper's Algorithm 1), with
  :mod:`easrl.demos.cut_points` (peak rules and scores) and :mod:`easrl.demos.episodes`.
* :mod:`easrl.demos.macro`: padded macro-action datasets with on/off channels.
"""
