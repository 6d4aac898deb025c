"""studies/09_dg_against_pn/screen_table.py: each run against the reference, case by case."""

import json
import subprocess

from tests.helpers import samples_csv, study_command


def test_screen_table_reads_each_run_against_the_reference_case_by_case(tmp_path):
    import math

    cases = [("f0", 0.1), ("f1", 0.3), ("f2", 0.7)]  # low, 0.2-0.5, moderate above 0.5
    for run, errors in (("dg", (2.0, 10.0, 20.0)), ("dg_k20", (1.0, 6.0, (30.0, 5.0))),
                        ("pn", (2.0, 10.0, 20.0)), ("miss", (1.0, math.inf, 30.0))):
        (tmp_path / run).mkdir()
        samples_csv(tmp_path / run / "samples.csv",
                    [(run, f, "", o, *(e if isinstance(e, tuple) else (e,)))
                     for (f, o), e in zip(cases, errors)])
    script = [*study_command("screen_table"),
              *(str(tmp_path / r / "samples.csv") for r in ("dg", "dg_k20", "pn", "miss"))]
    out = subprocess.run([*script, "--json", str(tmp_path / "s.json"), "--plot",
                          str(tmp_path / "s.png")], capture_output=True, text=True, check=True)
    assert ("The reference, dg: low 2.00 (n 1, 0 misses), moderate 15.00 (n 2, 0 misses), "
            "0.2-0.5 10.00 (n 1, 0 misses).") in out.stdout
    # dg_k20 - dg: low -1; moderate (-4 + 10) / 2 = +3, better on one of two; 0.2-0.5: -4
    assert ("| dg_k20 | 0 | 1.00 | 18.00 | 6.00 | -1.00 [-1.00, -1.00], 100 %, 1 | +3.00 "
            "[-4.00, +10.00], 50 %, 2 | -4.00 [-4.00, -4.00], 100 %, 1 |") in out.stdout
    assert "| pn | 0 | 2.00 | 15.00 | 10.00 | +0.00 [+0.00, +0.00], 0 %, 1 |" in out.stdout
    # the missed case f1 leaves the pairs: moderate is f2 alone, 0.2-0.5 is empty
    assert ("| miss | 1 | 1.00 | 30.00 | - | -1.00 [-1.00, -1.00], 100 %, 1 | +10.00 "
            "[+10.00, +10.00], 0 %, 1 | no pairs |") in out.stdout
    result = json.loads((tmp_path / "s.json").read_text())
    assert result["error"] == "rot_err_deg" and result["reference"]["run"] == "dg"
    assert [(b["label"], b["n"], b["misses"], b["mean"]) for b in result["reference"]["bins"]
            ] == [("low", 1, 0, 2.0), ("moderate", 2, 0, 15.0), ("0.2-0.5", 1, 0, 10.0)]
    assert [r["run"] for r in result["runs"]] == ["dg_k20", "pn", "miss"]
    assert [b["n"] for b in result["runs"][2]["bins"]] == [1, 1, 0]
    assert result["runs"][2]["bins"][2]["diff"] is None  # NaN is not JSON
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    sym = subprocess.run([*script[:5], "--error", "rot_err_sym_deg"], capture_output=True,
                         text=True, check=True)
    # dg_k20's f2 is 5 degrees off up to the symmetry: moderate (6 + 5) / 2, (-4 - 15) / 2
    assert sym.stdout.startswith("rot_err_sym_deg (deg).")
    assert ("| dg_k20 | 0 | 1.00 | 5.50 | 6.00 | -1.00 [-1.00, -1.00], 100 %, 1 | -9.50"
            in sym.stdout)
    # a reference that missed a case: counted in its line, and the case leaves every pair
    ref_miss = subprocess.run([*script[:3], str(tmp_path / "miss/samples.csv"),
                               str(tmp_path / "dg/samples.csv"), "--json",
                               str(tmp_path / "m.json")], capture_output=True, text=True,
                              check=True)
    assert "moderate 30.00 (n 2, 1 misses), 0.2-0.5 nan (n 1, 1 misses)." in ref_miss.stdout
    assert "| dg | 0 | 2.00 | 20.00 | - |" in ref_miss.stdout
    bins = json.loads((tmp_path / "m.json").read_text())["reference"]["bins"]
    assert bins[2] == {"label": "0.2-0.5", "n": 1, "misses": 1, "mean": None}
    (tmp_path / "short").mkdir()
    samples_csv(tmp_path / "short/samples.csv", [("x", "f0", "", 0.1, 1.0)])
    for bad, message in (([*script[:4], str(tmp_path / "short/samples.csv")],
                          "not the same cases (2 cases in one only)"),
                         ([*script, "--plot", str(tmp_path / "no/s.png")],
                          "--plot " + str(tmp_path / "no/s.png") + ": its folder does not exist")):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert done.stderr.startswith("screen_table: ") and "Traceback" not in done.stderr
