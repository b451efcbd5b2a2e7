"""The documentation builds (Sphinx with MyST, as ``make docs``) with warnings as errors: every
internal link, anchor and image of the README and the docs pages resolves, and the generated
pages (scenario reference, one page per example, the API reference from the docstrings) build.
No network."""

import shutil
from pathlib import Path

import pytest
from sphinx.cmd.build import build_main

# the MyST extension still reaches for Sphinx attributes deprecated for a later release
pytestmark = pytest.mark.filterwarnings("ignore:.*is deprecated:DeprecationWarning", "ignore::PendingDeprecationWarning")

DOCS = Path(__file__).resolve().parents[2] / "docs"


@pytest.fixture(scope="module")
def docs_copy(tmp_path_factory):
    """The docs with what their includes reach (README, changelog, the example scripts), laid
    out as in the repository: both tests build this one copy, the second incrementally."""
    root = tmp_path_factory.mktemp("repository")
    shutil.copytree(DOCS, root / "docs", ignore=shutil.ignore_patterns("_build", "generated"))
    shutil.copytree(DOCS.parent / "examples", root / "examples")
    for name in ("README.md", "CHANGELOG.md"):
        shutil.copy(DOCS.parent / name, root / name)
    return root


def build(root, warnings=None) -> int:
    report = ["-w", str(warnings)] if warnings else []
    return build_main(["-W", "--keep-going", "-q", *report, "-b", "html", str(root / "docs"), str(root / "html")])


def test_docs_build_without_warnings(docs_copy):
    assert build(docs_copy) == 0
    assert (docs_copy / "html" / "index.html").exists() and (docs_copy / "html" / "readme.html").exists()


def test_a_broken_link_fails_the_build(docs_copy):
    """After the first test's build only the edited page is read again (the generated pages keep
    their time stamps), so this build reports that page's warnings alone."""
    page = docs_copy / "docs" / "results.md"
    page.write_text(page.read_text() + "\nSee [a page](no_such_page.md).\n")
    warnings = docs_copy / "warnings.txt"
    assert build(docs_copy, warnings) != 0
    lines = [line for line in warnings.read_text().splitlines() if "WARNING" in line]
    assert lines and all("no_such_page.md" in line for line in lines)  # that link, and only it
