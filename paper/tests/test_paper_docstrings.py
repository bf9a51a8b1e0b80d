"""Every public class of the paper package documents a runnable example, and every module's
examples run (as tests/test_docstrings.py checks for easrl)."""

import ast
import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import paper

PACKAGE = Path(paper.__file__).parent
MODULES = sorted(m.name for m in pkgutil.walk_packages(paper.__path__, "paper."))


def _source(module: str) -> Path:
    path = PACKAGE.joinpath(*module.split(".")[1:])
    return path / "__init__.py" if path.is_dir() else path.with_suffix(".py")


def test_the_package_holds_the_report_modules():
    for name in ("paper.stats", "paper.runs", "paper.render", "paper.experiments.fetch"):
        assert name in MODULES


def test_every_public_class_has_an_example():
    missing = []
    for module in MODULES:
        for node in ast.parse(_source(module).read_text()).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                if ">>>" not in (ast.get_docstring(node) or ""):
                    missing.append(f"{module}.{node.name}")
    assert not missing, f"public classes without a '>>>' example in their docstring: {missing}"


@pytest.mark.parametrize("module", MODULES)
def test_module_examples_run(module):
    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
