"""The paper package's boundaries: the library never imports it, and no code branches on
an experiment's name (each experiment's spec carries its own table and verdicts)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _python_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def test_the_library_does_not_import_paper():
    importers = []
    for path in _python_files(ROOT / "easrl"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "paper" or n.startswith("paper.") for n in names):
                importers.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not importers, f"easrl/ imports paper: {importers}"


def test_no_code_compares_against_an_experiment_name():
    branches = []
    code = [p for p in _python_files(ROOT / "paper") if "tests" not in p.parts]
    assert any(p.name == "fetch.py" for p in code)
    for path in code:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Compare):
                values = [node.left, *node.comparators]
                literals = [
                    v.value
                    for value in values
                    for v in ast.walk(value)
                    if isinstance(v, ast.Constant) and isinstance(v.value, str)
                ]
                if any(text.startswith("paper_") for text in literals):
                    branches.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not branches, f"comparisons with an experiment's name: {branches}"


def test_run_history_is_data_not_code():
    """Dated notes, tracker numbers and who ran what live in paper/results/, not in code."""
    words = tuple(w.replace("_", "") for w in ("ses_sion ", "is_sue ", "(is_sue", "#is_sue"))
    found = []
    code = [*_python_files(ROOT / "paper"), *sorted((ROOT / "paper" / "conf").glob("*"))]
    for path in code:
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if any(w in line.lower() for w in words):
                found.append(f"{path.relative_to(ROOT)}:{i}")
    assert not found, f"run history in code: {found}"
