"""scripts/paired_compare.py: two samples.csv paired case by case, per occlusion bin."""

import json
import subprocess
import sys

from tests.helpers import ROOT, samples_csv, script_main


def test_paired_compare_pairs_two_samples_csv_by_case(tmp_path, capsys):
    # f0 twice, in two groups (a sim-sweep set repeats frame ids at every level)
    samples_csv(tmp_path / "a.csv", [("pn", "f0", "0.0", 0.1, 1.0), ("pn", "f0", "0.2", 0.1, 2.0),
                                     ("pn", "f2", "0.0", 0.5, 10.0),
                                     ("yolo", "f0", "0.0", 0.1, 99.0)])
    # B's rows in another order: pairing is by case, not by position
    samples_csv(tmp_path / "b.csv", [("dg", "f2", "0.0", 0.5, 4.0), ("dg", "f0", "0.2", 0.1, 3.0),
                                     ("dg", "f0", "0.0", 0.1, 2.0)])
    out = subprocess.run([sys.executable, str(ROOT / "scripts/paired_compare.py"),
                          str(tmp_path / "a.csv"), str(tmp_path / "b.csv"),
                          "--json", str(tmp_path / "out.json"), "--plot",
                          str(tmp_path / "out.png")],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    assert "| low | 2 | 0 / 0 | 1.50 | 2.50 | +1.00 [+1.00, +1.00] | 0 % |" in out.stdout
    assert (tmp_path / "out.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bins = {r["label"]: r for r in json.loads((tmp_path / "out.json").read_text())["bins"]}
    assert bins["moderate"]["diff"] == -6.0 and bins["moderate"]["verdict"] == "too few cases"
    assert bins["0.9-1.0"]["n"] == 0 and bins["0.9-1.0"]["diff"] is None  # NaN is not JSON
    assert "| 0.9-1.0 | 0 | 0 / 0 | no pairs |" in out.stdout and "nan" not in out.stdout
    # the symmetry-aware error: A's case f2 (plain 170) is 1 degree off the half turn
    samples_csv(tmp_path / "a_sym.csv", [("pn", "f0", "0.0", 0.1, 1.0),
                                         ("pn", "f0", "0.2", 0.1, 2.0),
                                         ("pn", "f2", "0.0", 0.5, 170.0, 1.0)])
    main = script_main("paired_compare")
    capsys.readouterr()
    assert main([str(tmp_path / "a_sym.csv"), str(tmp_path / "b.csv"), "--error",
                 "rot_err_sym_deg"]) == 0
    sym = capsys.readouterr().out
    assert "rot_err_sym_deg, degrees" in sym
    assert "| moderate | 1 | 0 / 0 | 1.00 | 4.00 | +3.00 [+3.00, +3.00] | 0 % |" in sym
    samples_csv(tmp_path / "c.csv", [("dg", "f0", "0.0", 0.1, 2.0)])
    samples_csv(tmp_path / "d.csv", [("dg", "f0", "0.0", 0.1, 2.0), ("dg", "f0", "0.0", 0.1, 3.0)])
    (tmp_path / "e.csv").write_text("method,occlusion,rot_err_deg\ndg,0.1,2.0\n")
    for other, message in (("c.csv", "not the same cases"), ("d.csv", "1 repeated"),
                           ("e.csv", "B " + str(tmp_path / "e.csv") + ": expected eval-run's")):
        assert main([str(tmp_path / "a.csv"), str(tmp_path / other)]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1
