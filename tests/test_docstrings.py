"""Every public class documents a runnable example, and every module's examples run.

``easrl.transform_config`` registers itself in Hydra's ConfigStore on import, so its
examples run in ``tests/test_transform_config.py`` (whose fixture removes the entries
again); here it is only read, never imported.
"""

import ast
import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import easrl

PACKAGE = Path(easrl.__file__).parent
MODULES = sorted(m.name for m in pkgutil.walk_packages(easrl.__path__, "easrl."))
IMPORTED_ELSEWHERE = {"easrl.transform_config"}


def _source(module: str) -> Path:
    parts = module.split(".")[1:]
    path = PACKAGE.joinpath(*parts)
    return path / "__init__.py" if path.is_dir() else path.with_suffix(".py")


def test_every_public_class_has_an_example():
    missing = []
    for module in MODULES:
        tree = ast.parse(_source(module).read_text())
        for node in tree.body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                if ">>>" not in (ast.get_docstring(node) or ""):
                    missing.append(f"{module}.{node.name}")
    assert not missing, f"public classes without a '>>>' example in their docstring: {missing}"


@pytest.mark.parametrize("module", sorted(set(MODULES) - IMPORTED_ELSEWHERE))
def test_module_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


PUBLIC_FUNCTIONS = [
    ("easrl.decoders", "save_decoder"),
    ("easrl.decoders", "load_decoder"),
    ("easrl.decoders.build", "build_decoder_from_demos"),
    ("easrl.decoders.skill_prior", "fit_prior_for_decoder"),
    ("easrl.demos.segmentation", "segment_episodes"),
    ("easrl.envs", "make_env"),
    ("easrl.envs", "make_expert"),
    ("easrl.train.run", "run_from_config"),
]


@pytest.mark.parametrize("module, name", PUBLIC_FUNCTIONS)
def test_every_public_api_function_has_an_example(module, name):
    """The README's "Public API" functions each document a runnable ``>>>`` example (run
    with their module's examples above)."""
    doc = getattr(importlib.import_module(module), name).__doc__ or ""
    assert ">>>" in doc, f"{module}.{name} has no '>>>' example"
