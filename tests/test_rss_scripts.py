"""scripts/run_with_rss.sh counts the whole process tree; scripts/plot_rss.py summarises it."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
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


def test_summary_splits_the_run_in_fifths(tmp_path):
    tsv = tmp_path / "rss.tsv"
    tsv.write_text("".join(f"{60 * i}\t{1024 * (100 + i)}\t1\n" for i in range(10)))
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_rss.py"), str(tsv), "--out",
                          str(tmp_path / "rss.png")], capture_output=True, text=True, check=True)
    rows = out.stdout.splitlines()[2:]
    assert rows[0] == "| 1/5 | 0.0-1.0 | 100 / 100 / 101 |"
    assert rows[-1] == "| 5/5 | 8.0-9.0 | 108 / 108 / 109 |"
    assert (tmp_path / "rss.png").stat().st_size > 0


def test_a_file_without_samples_is_a_one_line_error(tmp_path):
    tsv = tmp_path / "empty.tsv"
    tsv.write_text("")
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_rss.py"), str(tsv), "--out",
                          str(tmp_path / "x.png")], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip() == \
        f"plot_rss: {tsv}: expected at least 2 samples (time<TAB>KiB lines)"
