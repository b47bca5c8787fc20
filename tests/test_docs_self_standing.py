"""The repository's documentation stands on its own.

A user of the repository has only what is in it: no file outside ``tests/`` may point at the
project's steering documents (the ``../shared`` folder, ``interfaces.md``, ``bad-inputs.md``,
``hq-boundaries.md``, ``method.md``, ``literature.md``; the repository's own pages on those subjects
are ``docs/how-it-works.md`` and ``docs/sources.md``),
and every relative link of ``README.md`` and ``docs/*.md`` must lead to a file that exists.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Names of documents a user of the repository does not have.
FOREIGN = (
    "../shared",
    "interfaces.md",
    "bad-inputs.md",
    "hq-boundaries.md",
    "method.md",
    "literature.md",
)
_LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")


def _tracked() -> list[str]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60
        ).stdout
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [p for p in out.decode("utf-8").split("\0") if p]


def _text(path: Path) -> str | None:
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if b"\0" in data[:8192]:
        return None  # binary
    return data.decode("utf-8", errors="replace")


def _offences(rel: str, text: str) -> list[str]:
    """Lines of ``text`` that point at a document the repository does not have."""
    found = []
    for n, line in enumerate(text.splitlines(), 1):
        if any(name in line for name in FOREIGN):
            found.append(f"{rel}:{n}: {line.strip()[:160]}")
    return found


def test_no_file_outside_tests_points_at_the_steering_documents() -> None:
    found: list[str] = []
    for rel in _tracked():
        if rel.startswith("tests/"):
            continue
        text = _text(ROOT / rel)
        if text is not None:
            found.extend(_offences(rel, text))
    assert not found, "references to documents a user does not have:\n" + "\n".join(found)


def test_the_check_sees_what_it_must() -> None:
    bad = [
        "see ../shared/docs/interfaces.md",
        "the loop of method.md section 2",
        "(literature.md, recalled)",
        "safety rules of bad-inputs.md",
        "levels as in hq-boundaries.md",
    ]
    for line in bad:
        assert _offences("pio_inspect/x.py", line), line
        assert _offences("docs/x.md", line), line
    good = [
        "the loop of docs/how-it-works.md section 2",
        "see [the method](how-it-works.md) and [the sources](sources.md#detectors)",
    ]
    assert not _offences("docs/x.md", good[0])
    assert not _offences("docs/x.md", good[1])


def _markdown_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _links(text: str) -> list[str]:
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code blocks hold examples, not links
    text = re.sub(r"`[^`\n]*`", "", text)
    return [a or b for a, b in _LINK.findall(text)]


@pytest.mark.parametrize("page", _markdown_files(), ids=lambda p: p.name)
def test_every_relative_link_leads_to_a_file(page: Path) -> None:
    broken = []
    for target in _links(page.read_text(encoding="utf-8")):
        if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
            continue  # a URL (https:, mailto:) or an anchor on the same page
        path = target.split("#", 1)[0]
        if not (page.parent / path).exists():
            broken.append(target)
    assert not broken, f"{page.name}: links to missing files: {broken}"


def test_the_link_check_reads_links() -> None:
    text = "see [a](json.md#x), ![img](report.png) and `[not](a-link.md)`\n```\n[no](x.md)\n```"
    assert _links(text) == ["json.md#x", "report.png"]
