"""scripts/run_with_rss.sh: the resident memory of a whole process tree, sampled; the exit
status passes through."""

import subprocess
import sys

from tests.helpers import ROOT

CHILD = "import time; x = bytearray(80 * 2**20); x[::4096] = b'1' * len(x[::4096]); time.sleep(3)"


def test_rss_of_a_child_process_is_counted_and_the_exit_status_passes_through(tmp_path):
    log = tmp_path / "rss.tsv"
    parent = (f"import subprocess, sys; p = subprocess.run([sys.executable, '-c', {CHILD!r}]); "
              "sys.exit(3)")
    done = subprocess.run(["bash", str(ROOT / "scripts/run_with_rss.sh"), sys.executable, "-c",
                           parent], env={"RSS_LOG": str(log), "INTERVAL": "0.5",
                                         "PATH": "/usr/bin:/bin"})
    assert done.returncode == 3
    samples = [line.split("\t") for line in log.read_text().splitlines()]
    assert max(int(kib) for _, kib, _ in samples) > 80 * 1024  # the child's 80 MiB
    assert max(int(n) for _, _, n in samples) >= 2
