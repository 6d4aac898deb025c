"""Library output off the terminal (sim/core/quiet.py): what C code and Python print inside
the block lands in the log, nothing on the process's own stdout and stderr."""

import subprocess
import sys

from sim.core.quiet import quiet_import
from tests.helpers import ROOT


def test_c_and_python_output_go_to_the_log(tmp_path):
    """In a fresh process, as a command runs: C's buffered stdout, fd 2 and Python's print
    inside the block reach the log; only what is printed after it reaches the terminal."""
    log = tmp_path / "lib.log"
    code = ("import ctypes, os\nfrom sim.core.quiet import output_to\n"
            f"with output_to({str(log)!r}):\n"
            "    ctypes.CDLL(None).printf(b'from C, buffered\\n')\n"
            "    os.write(2, b'from fd 2\\n')\n"
            "    print('from Python')\n"
            "print('after')\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert (run.stdout, run.stderr) == ("after\n", "")
    text = log.read_text()
    assert "from C, buffered" in text and "from fd 2" in text and "from Python" in text


def test_quiet_import_drops_a_banner(tmp_path, capfd, monkeypatch):
    (tmp_path / "noisy_module_for_test.py").write_text(
        "import os\nos.write(1, b'BANNER\\n')\nVALUE = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = quiet_import("noisy_module_for_test")
    assert module.VALUE == 3 and quiet_import("noisy_module_for_test") is module
    assert "BANNER" not in capfd.readouterr().out
    sys.modules.pop("noisy_module_for_test")
