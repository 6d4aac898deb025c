"""The package layout (docs/design.md, "Architecture"): stages import one way and in no circle,
sim/ keeps at most a dozen modules at its top level, the maths loads no simulator, every name
is defined once, tests mirror the package tree and every module has a test that imports it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from tests.helpers import ROOT

PACKAGES = ("sim", "learn", "eval")


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the three packages (packages included)."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def imported(path: Path, package: str) -> set[str]:
    """Modules a file imports anywhere (function-level imports included), resolved to the
    longest dotted name that is one of ours or a name under it."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1]
                                + ([base] if base else []))
            names.add(base)
            names |= {f"{base}.{a.name}" for a in node.names}
    return names


def graph() -> dict[str, set[str]]:
    """Our module -> our modules it imports."""
    ours = modules()
    edges = {}
    for name, path in ours.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges[name] = {m for m in imported(path, package) if m in ours and m != name}
    return edges


def test_no_import_circle():
    edges = graph()
    state: dict[str, int] = {}  # 1 on the path, 2 done
    cycles = []

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycles.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_stages_import_one_way():
    """learn/ and eval/ use sim's core and dataset (and the readers), never the commands,
    the sweep's orchestration or inspection; sim imports neither learn nor eval; learn does
    not import eval."""
    edges = graph()
    bad = []
    for name, deps in edges.items():
        for dep in deps:
            if name.startswith(("learn", "eval")) and dep.startswith(
                    ("sim.cli", "sim.generate.sweep", "sim.dataset.inspect")):
                bad.append(f"{name} -> {dep}")
            if name.startswith("sim") and dep.startswith(("learn", "eval")):
                bad.append(f"{name} -> {dep}")
            if name.startswith("learn") and dep.startswith("eval"):
                bad.append(f"{name} -> {dep}")
            if name.startswith("sim.core") and not dep.startswith("sim.core"):
                bad.append(f"{name} -> {dep}")
    assert not bad, "imports against the pipeline:\n" + "\n".join(sorted(bad))


def test_at_most_twelve_modules_at_the_top_of_sim():
    top = sorted(p.name for p in (ROOT / "sim").glob("*.py"))
    assert len(top) <= 12, top


def test_the_maths_loads_no_simulator():
    code = ("import sys, learn.models, learn.rotations, eval.metrics; "
            "print(sorted(m for m in ('h5py', 'pyrender', 'OpenGL', 'pybullet') "
            "if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_only_the_render_stage_chooses_the_gl_platform():
    """Importing sim, or any stage but render, leaves PYOPENGL_PLATFORM alone."""
    code = ("import os, sim, sim.core.geometry, sim.dataset.shards, sim.generate.config; "
            "print(os.environ.get('PYOPENGL_PLATFORM'));"
            "import sim.render; print(os.environ.get('PYOPENGL_PLATFORM'))")
    env = {k: v for k, v in __import__("os").environ.items() if k != "PYOPENGL_PLATFORM"}
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["None", "osmesa"]


def test_every_class_name_is_defined_once():
    where: dict[str, list[str]] = {}
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                where.setdefault(node.name, []).append(name)
    twice = {k: v for k, v in where.items() if len(v) > 1}
    assert not twice, twice


def test_every_module_has_a_test_that_imports_it():
    tests = [p for p in (ROOT / "tests").rglob("test_*.py")]
    used = set()
    for path in tests:
        rel = path.relative_to(ROOT).with_suffix("").parts
        used |= imported(path, ".".join(rel[:-1]))
    missing = sorted(m for m, p in modules().items()
                     if p.name != "__init__.py" and m not in used)
    assert not missing, "modules no test imports: " + ", ".join(missing)


def test_tests_mirror_the_package_tree():
    """A test file under tests/<package>/<stage>/ is named after a module of that folder
    (test_<module>.py or test_<module>_<aspect>.py), or after the folder's package itself
    (its __init__); command-line tests are in tests/cli/, a script's in tests/scripts/ and a
    study's in tests/studies/, each named after its file."""
    children: dict[str, set[str]] = {}
    for name in modules():
        parent, _, leaf = name.rpartition(".")
        children.setdefault(parent, set()).add(leaf)
    children["scripts"] = {p.stem for p in (ROOT / "scripts").iterdir() if p.is_file()}
    children["studies"] = {p.stem for p in (ROOT / "studies").glob("*/*.py")}
    wrong = []
    for path in sorted((ROOT / "tests").rglob("test_*.py")):
        folder = path.parent.relative_to(ROOT / "tests").parts
        if not folder or folder[0] == "cli":
            continue
        stem = path.stem[len("test_"):]
        names = children.get(".".join(folder), set()) | {folder[-1]}
        if not any(stem == n or stem.startswith(n + "_") for n in names):
            wrong.append(str(path.relative_to(ROOT)))
    assert not wrong, "tests named after no module of their folder: " + ", ".join(wrong)


def top_level_imports(path: Path) -> set[str]:
    """The first part of every module a file imports (function-level imports included)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_the_package_imports_no_study_and_no_script():
    bad = sorted(name for name, path in modules().items()
                 if top_level_imports(path) & {"studies", "scripts", "tests"})
    assert not bad, "the package imports the lab: " + ", ".join(bad)


def test_no_script_imports_another_and_no_study_imports_a_script():
    """Code that tools, benchmarks and studies share lives in the package (or, for studies
    only, in studies/): a script is a command, never a library."""
    scripts = {p.stem for p in (ROOT / "scripts").glob("*.py")}
    bad = [f"{path.relative_to(ROOT)} imports {sorted(top_level_imports(path) & scripts)}"
           for path in sorted([*(ROOT / "scripts").glob("*.py"),
                               *(ROOT / "studies").rglob("*.py")])
           if top_level_imports(path) & (scripts | {"scripts"})]
    assert not bad, "\n".join(bad)


def test_every_script_is_named_in_the_docs():
    """scripts/ holds the tools and benchmarks a user is told of: each file is named in the
    README or a page of docs/."""
    docs = (ROOT / "README.md").read_text() + "".join(
        p.read_text() for p in sorted((ROOT / "docs").rglob("*.md")))
    missing = sorted(p.name for p in (ROOT / "scripts").iterdir()
                     if p.is_file() and f"scripts/{p.name}" not in docs)
    assert not missing, "scripts no page names: " + ", ".join(missing)


STUDY_SECTIONS = ("## Question", "## Commands", "## Result", "## Verdict")


def test_every_study_has_a_write_up_with_its_question_commands_result_verdict_and_date():
    """studies/<NN_topic>/README.md: a title, ``Date: YYYY-MM-DD`` and the four sections; the
    studies' index (studies/README.md) links every one."""
    import re

    index = (ROOT / "studies" / "README.md").read_text()
    wrong = []
    for folder in sorted(p for p in (ROOT / "studies").iterdir() if p.is_dir()
                         and re.fullmatch(r"\d\d_\w+", p.name)):
        readme = folder / "README.md"
        text = readme.read_text() if readme.is_file() else ""
        lacks = [s for s in STUDY_SECTIONS if s not in text]
        if not re.search(r"^Date: \d{4}-\d\d-\d\d", text, re.M):
            lacks.append("Date:")
        if f"{folder.name}/" not in index:
            lacks.append("a link from studies/README.md")
        if lacks:
            wrong.append(f"{folder.name}: {', '.join(lacks)}")
    assert not wrong, "\n".join(wrong)
