"""scripts/plot_rss.py: a run's memory summarised in fifths, and a file without samples refused
in one line."""

import subprocess
import sys

from tests.helpers import ROOT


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
