"""README stays a user's page: short, and its transform section is the tested one."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_readme_holds_the_tested_transform_section():
    """tests/test_transform.py runs docs/transform_readme_section.md; README must show it whole."""
    readme = (REPO / "README.md").read_text()
    section = (REPO / "docs" / "transform_readme_section.md").read_text()
    assert section in readme


def test_readme_is_short_and_links_to_pages_that_exist():
    import re

    readme = (REPO / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    links = re.findall(r"\]\(((?:docs|paper)/[^)#]+)\)", readme)
    assert links and all((REPO / link).exists() for link in links), links
