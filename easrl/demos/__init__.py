"""Demonstrations and what is cut from them.

* :mod:`easrl.demos.dataset`: demo datasets (collect, save, load without pickle) and loaders
  for users' own files.
* :mod:`easrl.demos.segmentation`: unsupervised segmentation (the paper's Algorithm 1).
* :mod:`easrl.demos.macro`: padded macro-action datasets with on/off channels.
"""
