"""scripts/plot_table1.py: Table 1 as a figure, each row by the error it is judged on."""

import subprocess
import sys

from tests.helpers import ROOT


def test_plot_table1_draws_each_row_by_its_judged_error_beside_the_paper(tmp_path):
    import math

    sys.path.insert(0, str(ROOT / "scripts"))
    from plot_table1 import plot

    from eval.table1 import Table1Row, write_table

    common = dict(n_low=100, n_moderate=100, epochs=15, train_frames=20000, command="c")
    rows = [Table1Row("pn", "drill", "synthetic", 2.0, 10.0, **common),
            Table1Row("pn", "clamp", "synthetic", 90.0, 88.0, loss="symmetric", low_sym=3.0,
                      moderate_sym=12.0, **common),
            Table1Row("dg", "pitcher", "real-scan", 5.0, 30.0, **common),
            Table1Row("pn", "drill", "synthetic", 4.0, 12.0, training="registered scan, "
                      "structured-light", **common)]
    panels = plot(rows, tmp_path / "t.png")
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    drill, clamp, scan_sl = panels["synthetic"]
    assert scan_sl.label == "drill\nPN\nregistered scan\nstructured-light"
    # the paper's PN+gt drill row is 6.5 / 13 (docs/design.md); the symmetric-loss clamp is
    # drawn by its symmetry-aware error
    assert (drill.low, drill.moderate, drill.paper_low, drill.paper_moderate) == (2.0, 10.0,
                                                                                 6.5, 13.0)
    assert (clamp.low, clamp.moderate, clamp.label) == (3.0, 12.0, "clamp\nPN sym")
    (pitcher,) = panels["real-scan"]
    assert math.isnan(pitcher.paper_low)  # the paper's table has no pitcher
    write_table(tmp_path / "t.json", rows)
    script = [sys.executable, str(ROOT / "scripts/plot_table1.py"), str(tmp_path / "t.json")]
    done = subprocess.run([*script, "--out", str(tmp_path / "u.png")], capture_output=True,
                          text=True, check=True, cwd=ROOT)
    assert done.stdout.startswith("plot_table1: 4 rows")
    bad = subprocess.run([*script, "--out", str(tmp_path / "no" / "u.png")],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "--out" in bad.stderr and "Traceback" not in bad.stderr
