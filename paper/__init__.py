"""The paper reproduction: experiment specs, the results report, probes and their scripts.

Nothing in the library (``easrl/``) imports this package; deleting it leaves the library
and its tests whole.
"""
