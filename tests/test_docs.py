"""The repository stands on its own: the README is a short guide whose links resolve, every
"docs/<page>.md, *Section*" reference in code, configs, tests and docs names a section that
exists, nothing cites a document outside the repository, and LICENSE and CITATION.cff exist."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
TEXT = (".py", ".md", ".yaml", ".toml", ".ino", ".cff", ".cfg", ".txt")
SKIP = {".git", ".venv", "outputs", "multirun", "__pycache__", ".pytest_cache", ".ruff_cache"}
DESIGN_SECTIONS = [
    "The model", "Relative-time distribution (Omega)", "Temporal weight",
    "Exact running time statistics", "Partially collapsed Gibbs and batching",
    "Metropolis-Hastings for v", "Initialisation", "Eq. 3 and the forgotten-action ranking",
    "Threshold and calibration", "forget_score windows", "Where the object is", "Clip to frame",
    "HMM baseline", "Temporal coherence",
]
# a reference: "docs/design.md, *Temporal weight*" (or "design.md, ..." inside docs/), possibly
# naming several sections and wrapped over lines
_REF = re.compile(r"(?<![\w/.-])(?:docs/)?([\w-]+\.md),((?:\s+(?:#\s*)?\*[^*\n]+\*,?)+)")


def _files():
    for path in sorted(ROOT.rglob("*")):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in SKIP or any(p in SKIP or p.endswith(".egg-info") for p in rel.parts):
            continue
        if path.is_file() and (path.suffix in TEXT or path.name == "Makefile"):
            yield path


def _headings(page: Path) -> set[str]:
    return {m.group(1).strip() for m in re.finditer(r"^#{2,3} (.+)$", page.read_text(), re.M)}


def test_readme_is_a_short_guide_whose_links_resolve():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 250
    assert "**Status" in text.split("## Install")[0]  # the status line comes first
    for section in ("## Install", "## Quickstart", "## The apps", "## Your own data",
                    "## Deploying on hardware", "## Python API", "## Results", "## Citation"):
        assert section in text, section
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert links
    for link in links:
        if not link.startswith("http"):
            assert (ROOT / link).exists(), link
    for page in ("docs/design.md", "docs/results.md", "docs/performance.md", "docs/hardware.md",
                 "docs/data-format.md", "scripts/README.md", "LICENSE", "CITATION.cff"):
        assert f"({page})" in text, f"README does not link {page}"


def test_design_page_has_the_agreed_sections():
    found = _headings(ROOT / "docs" / "design.md")
    assert [s for s in DESIGN_SECTIONS if s not in found] == []


def test_every_docs_reference_names_an_existing_section():
    refs = 0
    for path in _files():
        for m in _REF.finditer(path.read_text(errors="replace")):
            page = ROOT / "docs" / m.group(1)
            if m.group(1) == "README.md" or not page.is_file():
                continue
            headings = _headings(page)
            for title in re.findall(r"\*([^*]+)\*", m.group(2)):
                refs += 1
                where = f"{path.relative_to(ROOT)}: docs/{m.group(1)}, *{title}*"
                assert title in headings, f"{where}: no such section"
    assert refs > 20


def test_nothing_cites_a_document_outside_the_repository():
    # the developers' notes beside the project root; spelt N[O]TES so that this file does not
    # match a plain grep for the word itself
    outside = re.compile(r"N[O]TES( section| §|\.md| [0-9])|\.\./shared")
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in _files()
            for i, line in enumerate(p.read_text(errors="replace").splitlines(), 1)
            if outside.search(line)]
    assert hits == []


def test_license_and_citation():
    assert (ROOT / "LICENSE").read_text().startswith("MIT License")
    assert "the wbtm developers" in (ROOT / "LICENSE").read_text()
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    paper = cff["preferred-citation"]
    assert paper["title"].startswith("Watch-Bot: Unsupervised Learning for Reminding Humans")
    assert [a["family-names"] for a in paper["authors"]] == ["Wu", "Zhang", "Selman", "Savarese",
                                                             "Saxena"]
    assert paper["year"] == 2016 and cff["license"] == "MIT"


_PAGES = ["README.md", "CHANGELOG.md", "scripts/README.md", "notebooks/README.md",
          *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("page", _PAGES)
def test_every_repository_path_a_page_names_exists(page):
    """`wbtm/...`, `tests/...`, `conf/...` paths quoted in the guides are real files or folders
    (they go stale when code moves)."""
    text = (ROOT / page).read_text()
    paths = re.findall(r"`((?:wbtm|tests|conf|scripts|docs|notebooks)/[\w./-]*?)`", text)
    missing = [p for p in paths if "<" not in p and not (ROOT / p.rstrip("/")).exists()]
    assert missing == [], f"{page}: {missing}"


@pytest.mark.parametrize("page", sorted(p.name for p in (ROOT / "docs").glob("*.md")))
def test_docs_pages_link_only_to_files_that_exist(page):
    text = (ROOT / "docs" / page).read_text()
    for link in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if not link.startswith("http"):
            assert (ROOT / "docs" / link).exists(), f"docs/{page}: {link}"
