"""The documentation stands alone: every ``docs/...`` path named in the code and the docs
exists, and nothing cites a file outside the repository."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("sim", "learn", "eval", "scripts", "studies", "tests", "docs", "weights")
SUFFIXES = {".py", ".sh", ".md", ".toml", ".yaml", ".yml"}
DOCS_PATH = re.compile(r"(?<![\w./-])docs/[\w./-]*[\w/]")
#: a citation of the design page without its folder, or of a path outside the repository
OUTSIDE = re.compile(r"(?<![\w/.-])design\.md|\.\./shared|/work/shared|(?<![\w.-])shared/design")


def texts() -> dict[Path, str]:
    """Every source and documentation file of the repository but this test (whose patterns
    would match themselves)."""
    files = [p for d in FOLDERS for p in sorted((ROOT / d).rglob("*")) if p.suffix in SUFFIXES]
    files += [ROOT / "README.md", ROOT / "pyproject.toml"]
    return {p: p.read_text() for p in files
            if p.is_file() and p != Path(__file__).resolve() and "data" not in p.parts}


def test_files_and_docs_paths_are_found():
    found = {p.relative_to(ROOT).as_posix() for p in texts()}
    assert {"README.md", "docs/design.md", "sim/generate/shard.py", "learn/rotations.py"} <= found
    named = {m.group() for text in texts().values() for m in DOCS_PATH.finditer(text)}
    assert {"docs/format.md", "docs/design.md", "docs/conventions.md"} <= named


def test_every_docs_path_exists():
    missing = sorted({f"{p.relative_to(ROOT)}: {m.group()}" for p, text in texts().items()
                      for m in DOCS_PATH.finditer(text)
                      if not (ROOT / m.group().rstrip(".")).exists()})
    assert not missing, "docs paths that do not exist:\n" + "\n".join(missing)


def test_nothing_cites_a_file_outside_the_repository():
    outside = sorted(f"{p.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: "
                     f"{m.group()}" for p, text in texts().items()
                     for m in OUTSIDE.finditer(text))
    assert not outside, "citations outside the repository:\n" + "\n".join(outside)


CODE_PATH = re.compile(
    r"(?<![\w./-])(?:sim|learn|eval|scripts|studies|tests)/[\w./-]*\.(?:py|sh|c|md)\b")


def test_every_code_path_named_in_the_docs_exists():
    """A file of the repository named in the README, a page, a docstring or a comment
    (``sim/control/rootfind.py``) exists: a move that leaves a page behind is noticed."""
    missing = sorted({f"{p.relative_to(ROOT)}: {m.group()}" for p, text in texts().items()
                      for m in CODE_PATH.finditer(text) if not (ROOT / m.group()).exists()})
    assert not missing, "paths that do not exist:\n" + "\n".join(missing)


def test_readme_is_a_short_front_door_with_a_picture():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 160
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text)
    assert pictures and all((ROOT / p).is_file() for p in pictures)
    for command in ("bash scripts/demo.sh", "bash scripts/test.sh"):
        assert command in text


TICKET = re.compile(r"\b(?:issues?|tickets?) #?\d+\b", re.IGNORECASE)


def test_nothing_cites_a_ticket_number():
    """The docs and the code say what, not which ticket: a reader of the repository cannot look
    an issue number up."""
    cited = sorted(f"{p.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: {m.group()}"
                   for p, text in texts().items() for m in TICKET.finditer(text))
    assert not cited, "ticket numbers:\n" + "\n".join(cited)


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_every_relative_link_of_the_pages_resolves():
    """Links of the README, docs/*.md and the studies' write-ups (images included) point at
    files or folders of the repository."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
             *sorted((ROOT / "studies").rglob("README.md")), ROOT / "weights" / "README.md"]
    broken = sorted(f"{p.relative_to(ROOT)}: {m.group(1)}" for p in pages
                    for m in LINK.finditer(p.read_text())
                    if "://" not in m.group(1) and not (p.parent / m.group(1)).exists())
    assert not broken, "broken links:\n" + "\n".join(broken)


def test_the_results_page_is_short_linked_and_its_table_is_the_commands_output():
    """docs/results.md: at most 250 lines, linked from the README, and its Table 1 exactly
    what ``python -m eval.table1 markdown docs/results/table1.json`` prints."""
    from eval.table1 import markdown, read_table

    text = (ROOT / "docs" / "results.md").read_text()
    assert len(text.splitlines()) <= 250
    assert "docs/results.md" in (ROOT / "README.md").read_text()
    section = text.split("<!-- table1:begin -->\n", 1)[1].split("\n<!-- table1:end -->", 1)[0]
    assert section.strip() == markdown(read_table(ROOT / "docs/results/table1.json")).strip()


def test_the_readmes_drill_rows_are_the_tables():
    """The README's short table (drill, PN and DG, synthetic and real-scan) holds the figures
    of docs/results/table1.json: low / 0.2 <= O < 0.5 / O >= 0.2, to one decimal."""
    from eval.table1 import CLEAN, read_table

    rows = {(r.method, r.test): r for r in read_table(ROOT / "docs/results/table1.json")
            if r.object == "drill" and r.loss == "geodesic" and r.training == CLEAN}
    lines = {"synthetic": "| ours, synthetic test |",
             "real-scan": "| ours, scenes of the real YCB scan"}
    readme = (ROOT / "README.md").read_text().splitlines()
    for test, start in lines.items():
        (line,) = [x for x in readme if x.startswith(start)]
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        for method, cell in zip(("pn", "dg"), cells):
            r = rows[(method, test)]
            assert cell == f"{r.low:.1f} / {r.moderate_under_half:.1f} / {r.moderate:.1f}", (
                method, test, cell)
