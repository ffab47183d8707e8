"""The documentation holds together: every relative link in README.md and docs/ resolves to a
file (and an ``#anchor`` to a heading of it), the README stays a short reference whose first
bash block is the two commands ``.ci/run`` runs, no text points outside the repository (nor at the
tracker's issue numbers), and every table generated from a result file (``docs/generate.py``) is
what its result file gives today.

Fast: reads files only, runs no simulation.
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted([README, *(ROOT / "docs").rglob("*.md")])
README_MAX_LINES = 360  # "at most about 350": the reference a user reads first; detail goes to docs/
# names of files outside this repository that texts used to cite, and the tracker's labels
OUTSIDE = ("NOTES.md", "TAICHI.md", "../shared", '/ "shared"', "pass of issue", "the issue's")
TRACKER = re.compile(r"\bissue \d+", re.I)

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^(```|~~~)")


def _prose(text: str) -> str:
    """The text without its fenced code blocks (a link inside code is not a link)."""
    out, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            out.append(line)
    return "\n".join(out)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = heading.strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in _prose(path.read_text(encoding="utf-8")).splitlines():
        m = re.match(r"^#{1,6}\s+(.*)$", line)
        if not m:
            continue
        base = slug(m.group(1))
        k = seen.get(base, 0)
        seen[base] = k + 1
        out.add(base if k == 0 else f"{base}-{k}")
    return out


def _links(path: Path):
    for target in LINK.findall(_prose(path.read_text(encoding="utf-8"))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        yield target


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves_to_a_file_and_heading(doc):
    broken = []
    for target in _links(doc):
        file_part, _, anchor = target.partition("#")
        dest = (doc.parent / file_part).resolve() if file_part else doc
        if not dest.exists():
            broken.append(f"{target}: no such file")
            continue
        if anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(f"{target}: no heading #{anchor} in {dest.relative_to(ROOT)}")
    assert not broken, f"{doc.relative_to(ROOT)}: " + "; ".join(broken)


def test_readme_is_a_short_reference():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}); move detail to docs/"


def test_readme_first_bash_block_is_the_install_and_test_commands():
    """``.ci/run`` runs the first ```bash block's lines: line 1 installs and runs the main job,
    line 2 runs the tests."""
    text = README.read_text(encoding="utf-8")
    m = re.search(r"^```bash\n(.*?)^```$", text, re.S | re.M)
    assert m, "README.md has no ```bash block"
    lines = [re.sub(r"\s*#.*$", "", ln).strip() for ln in m.group(1).splitlines()]
    lines = [ln for ln in lines if ln]
    assert len(lines) == 2, lines
    assert lines[0].startswith('pip install -e ".[test]"') and "tmps run scenes/pipe_in_tank.py" in lines[0]
    assert lines[1].startswith("python -m pytest")


def _texts():
    for top in ("tmps", "scenes", "examples", "docs", "benchmarks", "tests"):
        for path in sorted((ROOT / top).rglob("*")):
            if path.is_file() and path.suffix in (".py", ".md", ".txt", ".toml", ".cfg") and path != Path(__file__):
                yield path
    yield README


def test_no_text_points_outside_the_repository():
    found = []
    for path in _texts():
        text = path.read_text(encoding="utf-8", errors="replace")
        for name in OUTSIDE:
            if name in text:
                found.append(f"{path.relative_to(ROOT)}: {name}")
        found += [f"{path.relative_to(ROOT)}: {m}" for m in sorted(set(TRACKER.findall(text)))]
    assert not found, "texts cite files outside the repository: " + ", ".join(found)


def test_slug_follows_githubs_rule():
    assert slug("The paper's case (`scenes/pipe_in_tank.py`)") == "the-papers-case-scenespipe_in_tankpy"
    assert slug("Schemes: the physical model by name") == "schemes-the-physical-model-by-name"
    assert slug("The pipe at l0 = 2 mm (`tmps bench`)") == "the-pipe-at-l0--2-mm-tmps-bench"


def _generator():
    spec = importlib.util.spec_from_file_location("docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_generated_table_is_what_its_result_file_gives():
    """A figure lives in one result file; a table quoting it is regenerated in memory and must equal
    the committed text (after changing a result file: ``python docs/generate.py``)."""
    stale = _generator().check()
    assert not stale, "stale generated table(s), run python docs/generate.py: " + ", ".join(stale)


def test_the_run_times_benches_and_validation_tables_are_generated():
    """The run times, the pipe and dam-break benches and validation's main tables are generated, so
    their figures have one home under benchmarks/results/."""
    names = {b.split(": ")[1] for b in _generator().blocks()}
    want = {"run-times", "pipe-bench", "dam-bench", "peer-side-by-side", "pipe-convergence",
            "hydrostatic-lattices", "still-tank", "classroom", "worksheet-twins"}
    assert want <= names, f"not generated: {sorted(want - names)}"
