"""The documentation as a newcomer follows it: every relative Markdown link and every repository
path a document names in backticks exists, the top-level README stays one page (at most 300
lines), and no document points out of the product into the developers' shared folder beside it.

The documents are README.md and every ``*.md`` under fmus/, modelica/, python/ and scenarios/.
A backticked path is one that starts with a top-level folder (``python/mvp/x.py``,
``scenarios/y.toml``, ``fmus/...``), read from the repository's root or from the document's own
folder, or with ``./`` or ``../``, read from the document's folder. Paths under what ``make``
generates (``results/``, ``fmus/build/``, ``.venv/``), home paths (``~/``), URLs, globs (``*``)
and placeholders (``<...>``) are not checked. Code blocks are not read: their paths are
examples, and the layout tree names files relative to its folders.
"""
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
MAX_README_LINES = 300
DOC_DIRS = ("fmus", "modelica", "python", "scenarios")
#: the folders a repository path starts with
TOP_LEVEL = ("fmus", "modelica", "python", "scenarios", "tests", ".ci")
#: made by make or by a run, not in the repository: named in the documents, never checked
GENERATED = ("results/", "fmus/build/", ".venv/")

_FENCE = re.compile(r"^[ \t]*(```|~~~).*?^[ \t]*\1[^\n]*$", re.M | re.S)
_CODE_SPAN = re.compile(r"(`+)(.+?)\1", re.S)
_LINK = re.compile(r"\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")
_TOKEN_SPLIT = re.compile(r"[\s,;()'\"`\[\]=]+")
_PLACEHOLDER = re.compile(r"[*<>{}$|]")


def _documents() -> list[Path]:
    docs = [README]
    for folder in DOC_DIRS:
        for path in sorted((REPO / folder).rglob("*.md")):
            parts = path.relative_to(REPO).parts
            if parts[:2] == ("fmus", "build") or any(p == "__pycache__" or p.endswith(".egg-info") for p in parts):
                continue
            docs.append(path)
    return docs


DOCUMENTS = _documents()


def _prose(text: str) -> str:
    """``text`` without its fenced code blocks."""
    return _FENCE.sub("", text)


def _links(text: str) -> list[str]:
    """The targets of the Markdown links ``[text](target)`` outside code."""
    return _LINK.findall(_CODE_SPAN.sub("code", _prose(text)))


def _code_paths(text: str) -> list[str]:
    """The repository paths named inside inline code spans."""
    found = []
    for match in _CODE_SPAN.finditer(_prose(text)):
        for token in _TOKEN_SPLIT.split(match.group(2)):
            token = token.rstrip(".:")
            if not token or _PLACEHOLDER.search(token):
                continue
            if token.startswith(("./", "../")) or token.split("/", 1)[0] in TOP_LEVEL and "/" in token:
                found.append(token)
    return found


def _generated(path: Path) -> bool:
    try:
        relative = path.resolve().relative_to(REPO).as_posix()
    except ValueError:
        return False
    return any(relative == g.rstrip("/") or relative.startswith(g) for g in GENERATED)


def _inside_repo(path: Path) -> bool:
    try:
        path.resolve().relative_to(REPO)
        return True
    except ValueError:
        return False


def _name(doc: Path) -> str:
    return doc.relative_to(REPO).as_posix()


@pytest.mark.parametrize("doc", DOCUMENTS, ids=_name)
def test_relative_links_resolve(doc):
    broken = []
    for target in _links(doc.read_text()):
        if _URL.match(target) or target.startswith("#"):
            continue
        path_part = target.split("#", 1)[0].split("?", 1)[0]
        if not path_part or path_part.startswith("~") or _PLACEHOLDER.search(path_part):
            continue
        resolved = doc.parent / path_part
        if _generated(resolved):
            continue
        if not _inside_repo(resolved) or not resolved.exists():
            broken.append(target)
    assert not broken, f"{_name(doc)}: links to nothing in the repository: {broken}"


@pytest.mark.parametrize("doc", DOCUMENTS, ids=_name)
def test_backticked_paths_exist(doc):
    missing = []
    for token in _code_paths(doc.read_text()):
        if token.startswith(("./", "../")):
            candidates = [doc.parent / token]
        else:
            candidates = [REPO / token, doc.parent / token]
        if any(_generated(c) for c in candidates):
            continue
        if not any(_inside_repo(c) and c.exists() for c in candidates):
            missing.append(token)
    assert not missing, f"{_name(doc)}: names paths that do not exist: {sorted(set(missing))}"


def test_readme_is_one_page():
    n = len(README.read_text().splitlines())
    assert n <= MAX_README_LINES, (f"README.md has {n} lines (at most {MAX_README_LINES}): move the detail "
                                   "into the topic document beside what it describes and link it")


#: the developers' folder beside the checkout, which users do not have (spelt in two parts so that
#: this file does not itself point there)
OUTSIDE = "../" + "shared"


@pytest.mark.parametrize("doc", DOCUMENTS, ids=_name)
def test_no_document_points_into_shared(doc):
    lines = [i for i, line in enumerate(doc.read_text().splitlines(), 1) if OUTSIDE in line]
    assert not lines, f"{_name(doc)}: points into {OUTSIDE} (outside the product) at line(s) {lines}"


def test_the_checks_see_links_and_paths():
    """The parsers themselves: a link, a backticked path, a placeholder, a fenced block."""
    text = ("See [the format](../python/mvp/scenario.py#top) and `python/mvp/cosim/campaign.py`, "
            "`results/<scenario>/summary.json`, `scenarios/*.toml`, `pytest tests/test_docs.py -k x`.\n"
            "```\n`fmus/not-there.fmu` [no](nowhere.md)\n```\n")
    assert _links(text) == ["../python/mvp/scenario.py#top"]
    assert _code_paths(text) == ["python/mvp/cosim/campaign.py", "tests/test_docs.py"]
