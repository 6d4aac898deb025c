"""Run a benchmark's measuring function with another checkout's ``sim``, for before/after
figures from one run (bench_physics ``--against``, bench_silhouettes ``--baseline``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent


def measure_in(tree: str | None, module: str, function: str, *args) -> dict:
    """``module.function(*args)`` (a script of this folder; JSON-serialisable arguments and
    result) in a fresh interpreter whose ``sim`` comes from ``tree`` (None: this checkout)."""
    root = Path(tree).resolve() if tree else SCRIPTS.parent
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        code = (f"import json, {module}; json.dump({module}.{function}(*json.loads("
                f"{json.dumps(list(args))!r})), open({out.name!r}, 'w'))")
        env = {**os.environ, "PYTHONPATH": os.pathsep.join((str(root), str(SCRIPTS)))}
        subprocess.run([sys.executable, "-c", code], env=env, cwd=root, check=True)
        return json.loads(Path(out.name).read_text())
