"""Every citation in the repository can be followed from a clone of the repository alone.

Facts from the project's reference sheets live in docs/reference-data.md; comments cite its numbered
sections ("docs/reference-data.md W5.3", or "W5.3" alone in a file that names the document) or a
public source. Nothing may point at the sheets themselves or at the issue tracker's wording.
"""

from __future__ import annotations

import fnmatch
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REFERENCE = "docs/reference-data.md"

#: Files left out of the citation check (none: every tracked file is checked).
FILES_EDITED_ON_ANOTHER_BRANCH: tuple[str, ...] = ()

# Written so that this file does not match itself.
_OUT_OF_REPO = re.compile(r"wam\.md|drake-note[s]|\bthe\s+brief\b", re.IGNORECASE)
_HEADING = re.compile(r"^#{1,6}\s+([WD]\d{0,2}(?:\.\d{1,2})?)\s", re.MULTILINE)
# "docs/reference-data.md W5.3" (a bare "5.3" after the name is caught too, as no section) ...
_CITATION = re.compile(r"docs/reference-data\.md`?,?[ \t]+(?:section[ \t]+)?([WD]?\d[\d.]*\d|[WD]?\d)")
# ... and "W5.3" or "D1" alone, in a file that names docs/reference-data.md.
_SHORT_CITATION = re.compile(r"(?<![\w.])([WD]\d{1,2}(?:\.\d{1,2})?)(?!\w)")


def _tracked() -> dict[str, str]:
    """Text of every tracked file, by its path relative to the repository."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                             check=True).stdout.decode()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = {}
    for rel in filter(None, out.split("\0")):
        path = REPO / rel
        if path.is_file():
            files[rel] = path.read_bytes().decode("utf-8", errors="replace")
    assert REFERENCE in files
    return files


def _sections() -> set[str]:
    return set(_HEADING.findall((REPO / REFERENCE).read_text(encoding="utf-8")))


def test_nothing_cites_the_out_of_repo_sheets_or_the_issue_tracker():
    found = []
    for rel, text in _tracked().items():
        if rel == REFERENCE or any(fnmatch.fnmatch(rel, p) for p in FILES_EDITED_ON_ANOTHER_BRANCH):
            continue
        for number, line in enumerate(text.splitlines(), 1):
            if _OUT_OF_REPO.search(line):
                found.append(f"{rel}:{number}: {line.strip()}")
    assert not found, "cite docs/reference-data.md or a public source instead:\n" + "\n".join(found)


def test_the_reference_document_has_numbered_sections():
    sections = _sections()
    assert {"W1.2", "W2.1", "W5.3", "D1", "D2", "D3"} <= sections


def test_every_reference_data_citation_names_an_existing_section():
    sections = _sections()
    bad = []
    for rel, text in _tracked().items():
        if REFERENCE not in text:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            cited = set(_CITATION.findall(line)) | set(_SHORT_CITATION.findall(line))
            bad += [f"{rel}:{number}: {s}" for s in sorted(cited - sections)]
    assert not bad, f"no such section in {REFERENCE}:\n" + "\n".join(bad)
