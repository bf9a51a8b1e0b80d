"""TorchRL's Hydra config groups in the global ConfigStore, for a test's duration only.

Importing ``torchrl.trainers.algorithms.configs`` (and ``easrl.transform_config``, which
builds on it) fills Hydra's process-wide ConfigStore with TorchRL's groups (``logger/csv``,
``logger/wandb``, ``env/gym``...). Hydra then takes those as schemas for easrl's own
``conf/logger/csv.yaml`` and friends, and composing ``conf/config.yaml`` with them fails.
:func:`torchrl_configs` imports them once, keeps the entries they add aside, and puts them in
the store only inside its ``with`` block, whatever order the tests run in.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from hydra.core.config_store import ConfigStore

_ADDED: dict[tuple[str, ...], Any] = {}


def entries(repo: dict, prefix: tuple[str, ...] = ()) -> set[tuple[str, ...]]:
    """Every leaf path of a ConfigStore repo (nested dicts)."""
    out: set[tuple[str, ...]] = set()
    for key, value in repo.items():
        if isinstance(value, dict):
            out |= entries(value, (*prefix, key))
        else:
            out.add((*prefix, key))
    return out


def _added_entries() -> dict[tuple[str, ...], Any]:
    """The entries TorchRL's configs and ``easrl.transform_config`` add (taken out of the store)."""
    if not _ADDED:
        store = ConfigStore.instance()
        before = entries(store.repo)
        importlib.import_module("torchrl.trainers.algorithms.configs")
        importlib.import_module("easrl.transform_config").register_configs()
        for path in entries(store.repo) - before:
            node = store.repo
            for key in path[:-1]:
                node = node[key]
            _ADDED[path] = node.pop(path[-1])
    return _ADDED


@contextmanager
def torchrl_configs() -> Iterator[ConfigStore]:
    """The ConfigStore with TorchRL's groups and easrl's ``transform/latent_action`` in it."""
    store = ConfigStore.instance()
    added = _added_entries()
    for path, value in added.items():
        node = store.repo
        for key in path[:-1]:
            node = node.setdefault(key, {})
        node[path[-1]] = value
    try:
        yield store
    finally:
        for path in added:
            node = store.repo
            for key in path[:-1]:
                node = node.get(key, {})
            node.pop(path[-1], None)
