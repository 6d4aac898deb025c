"""Scripts for long runs: run_with_rss.sh counts the whole process tree, plot_rss.py and
plot_run.py summarise memory and learning curves, study_scenes.py trains one run per
training set."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eval.results import Score
from eval.samples import write_samples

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


def test_plot_run_tables_a_runs_epochs_cumulatively(tmp_path):
    run = tmp_path / "pn"
    run.mkdir()
    (run / "metrics.csv").write_text(
        "epoch,samples,train_loss_deg,val_error_deg,val_sym_error_deg,samples_per_s,seconds\n"
        "1,100,90.0,100.0,100.0,50.0,2.0\n2,100,45.04,60.0,60.0,25.0,4.0\n")
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_run.py"), str(run), "--out",
                          str(tmp_path / "c.png")], capture_output=True, text=True, check=True)
    assert "| 2 | 200 | 45.0 | 60.0 | 25 | 0.1 |" in out.stdout.splitlines()
    assert (tmp_path / "c.png").stat().st_size > 0


def test_plot_run_reads_the_history_a_checkpoint_or_weights_file_records(tmp_path):
    """A learn-train checkpoint's history and a shipped weights file's (its run's 15 epochs
    of 140 steps of 128 segments) are tabled like a run folder's metrics.csv, the
    symmetry-aware validation error in a column of its own where it differs; a file that is
    not ours, or records no epoch, is a one-line error naming it."""
    from learn.checkpoint import save_checkpoint

    epoch = {"epoch": 1, "samples": 100, "train_loss_deg": 90.0, "val_error_deg": 100.0,
             "val_sym_error_deg": 100.0, "samples_per_s": 50.0, "seconds": 2.0}
    save_checkpoint(tmp_path / "last.pt", {"history": [
        epoch, {**epoch, "epoch": 2, "train_loss_deg": 45.04, "val_sym_error_deg": 20.0}]})
    shipped = ROOT / "weights/pn_drill.pt"
    out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_run.py"),
                          str(tmp_path / "last.pt"), str(shipped), "--out",
                          str(tmp_path / "c.png")], capture_output=True, text=True, check=True)
    lines = out.stdout.splitlines()
    assert "| 2 | 200 | 45.0 | 100.0 | 20.0 | 50 | 0.1 |" in lines
    assert lines[lines.index("pn_drill:") + 2] == ("| epoch | samples seen | train loss (deg) | "
                                                   "val error (deg) | samples/s | minutes |")
    assert [line.split(" | ")[1] for line in lines if line.startswith("| 15 |")] == ["268,800"]
    bad = tmp_path / "notes.pt"
    bad.write_text("not a checkpoint")
    save_checkpoint(tmp_path / "empty.pt", {})
    for path, why in ((bad, "not a readable checkpoint, truncated or damaged (UnpicklingError)"),
                      (tmp_path / "empty.pt", "records no epoch (not a learn-train checkpoint "
                                              "or weights file)")):
        out = subprocess.run([sys.executable, str(ROOT / "scripts/plot_run.py"), str(path),
                              "--out", str(tmp_path / "d.png")], capture_output=True, text=True)
        assert out.returncode == 2
        assert out.stderr.strip() == f"plot_run: RUN {path}: {why}"
    assert not (tmp_path / "d.png").exists()


def test_study_scenes_trains_one_run_per_set_and_writes_its_section(tmp_path, drill80):
    """Two sets of 80 frames (4 scenes x 20 views, 2 x 40): one run each, the table in the
    doc's scenes section (rows by scenes), both plots; a rerun trains nothing again."""
    from sim.cli.generate import main

    other = tmp_path / "v40"
    assert main(["--objects", "drill", "--frames", "80", "--frames-per-shard", "40",
                 "--views-per-scene", "40", "--distractors", "2:3", "--workers", "2",
                 "--modalities", "points", "--out", str(other)]) == 0
    doc = tmp_path / "learning.md"
    doc.write_text("# Learning\n\nbefore\n\n<!-- scenes:begin -->\nold\n<!-- scenes:end -->\n"
                   "\nafter\n")
    command = [sys.executable, str(ROOT / "scripts/study_scenes.py"), "--train", str(other),
               str(drill80), "--test", str(drill80), "--runs", str(tmp_path / "runs"),
               "--epochs", "1", "--batch-size", "16", "--doc", str(doc), "--plots",
               str(tmp_path / "img")]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-2000:]
    text = doc.read_text()
    assert "old" not in text and text.startswith("# Learning\n\nbefore") and "after" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and " x " in line
            and "frames" not in line]
    assert [row.split(" | ")[0] for row in rows] == ["| 2 x 40", "| 4 x 20"]
    assert all(row.split(" | ")[1] == "80" for row in rows)
    assert (tmp_path / "img" / "learning_scenes_pn.png").stat().st_size > 0
    assert (tmp_path / "img" / "learning_scenes_pn_curves.png").stat().st_size > 0
    again = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    assert again.returncode == 0 and "==" not in again.stdout  # nothing trained again


def test_study_scenes_refuses_sets_of_different_sizes(tmp_path, drill80, reference):
    done = subprocess.run([sys.executable, str(ROOT / "scripts/study_scenes.py"), "--train",
                           str(drill80), str(reference), "--test", str(drill80), "--runs",
                           str(tmp_path / "runs")], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 2
    assert "--train: the sets must have one frame count, got [6, 80]" in done.stderr
    assert "Traceback" not in done.stderr


def test_table1_rows_writes_rows_weights_and_both_tables(tmp_path, drill80, tiny_runs):
    """A finished tiny PN run as runs/pn_drill, drill80 as its training and test data: one
    synthetic row with the weights file's sha256, the float16 file's figures and the test
    set's digest, and the tables between their markers; the unfinished runs are skipped, a row
    already in the table (the shipped PN banana's) is kept in both tables, and a kept row
    whose weights file is gone stops the script before it writes anything."""
    import hashlib
    import shutil
    from dataclasses import replace

    from eval.table1 import dataset_digest, read_table, write_table

    runs, data = tmp_path / "runs", tmp_path / "data"
    (runs / "pn_drill").mkdir(parents=True)
    shutil.copy(tiny_runs["pn"], runs / "pn_drill" / "last.pt")
    data.mkdir()
    for name in ("drill_train", "drill_test"):
        (data / name).symlink_to(drill80)
    doc, wdoc, table = tmp_path / "learning.md", tmp_path / "weights.md", tmp_path / "t.json"
    doc.write_text("# L\n\n<!-- table1:begin -->\nold\n<!-- table1:end -->\n\nrest\n")
    wdoc.write_text("# W\n<!-- precision:begin -->\n<!-- precision:end -->\n")
    (banana,) = [r for r in read_table(ROOT / "docs/results/table1.json")
                 if r.weights == "weights/pn_banana.pt" and r.test == "synthetic"]
    write_table(table, [banana])
    script = [sys.executable, str(ROOT / "scripts/table1_rows.py"), "--runs", str(runs),
              "--data", str(data), "--reports", str(tmp_path / "reports"), "--table", str(table),
              "--doc", str(doc), "--weights", str(tmp_path / "w"), "--weights-doc", str(wdoc),
              "--figure", str(tmp_path / "t.png")]
    out = subprocess.run(script, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "dg_drill: not finished, skipped" in out.stderr and "warning" not in out.stderr
    kept, row = json.loads(table.read_text())["rows"]
    assert kept == banana.to_json()
    weights = Path(row["weights"])
    assert row["sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()
    assert (row["method"], row["object"], row["test"], row["epochs"]) == ("pn", "drill",
                                                                         "synthetic", 1)
    assert row["train_frames"] == 80 and row["command"].startswith("learn-train --data data/")
    assert row["test_digest"] == dataset_digest(json.loads((drill80 / "manifest.json")
                                                           .read_text()))
    text = doc.read_text()
    assert "old" not in text and text.endswith("rest\n") and "| drill | PN | geodesic |" in text
    assert "| banana | PN | geodesic | synthetic |" in text
    line = next(x for x in wdoc.read_text().splitlines() if x.startswith(f"| {weights} |"))
    assert line.split("|")[5].strip() == f"{row['fp16_low']:.3f} / {row['fp16_moderate']:.3f}"
    diff = [abs(float(v)) for v in line.split("|")[-2].split("/")]
    assert max(diff) < 0.5  # float16 weights move these figures by less than half a degree
    assert (f"| weights/pn_banana.pt | synthetic | 1.68 | {banana.low:.3f} / "
            f"{banana.moderate:.3f} | {banana.fp16_low:.3f} / {banana.fp16_moderate:.3f} |"
            in wdoc.read_text())

    write_table(table, [replace(banana, weights="weights/gone.pt"), *read_table(table)[1:]])
    before = {p: p.read_bytes() for p in (table, doc, wdoc)}
    out = subprocess.run(script, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines()[-1] == (
        "table1_rows: banana pn synthetic: its weights file weights/gone.pt is missing "
        "(no table written)")
    assert {p: p.read_bytes() for p in before} == before


def test_study_precision_verdict_against_the_seed_spread():
    sys.path.insert(0, str(ROOT / "scripts"))
    from study_precision import verdict

    def runs(fp32, bf16):
        return [{"precision": p, "test_mean_deg": v} for p, vs in (("fp32", fp32),
                                                                  ("bf16", bf16)) for v in vs]
    assert verdict(runs([10.0, 12.0], [11.5, 12.5]))[0] == "within the seed-to-seed spread"
    text, spread, gap = verdict(runs([25.0, 26.04], [23.39, 23.2]))
    assert text == "outside the seed-to-seed spread, below float32's"
    assert round(spread, 2) == 1.04 and round(gap, 3) == -2.225
    assert verdict(runs([10.0, 10.5], [12.0, 12.0]))[0].endswith("above float32's")


def samples_csv(path: Path, rows: list[tuple]) -> Path:
    """A samples.csv of (method, frame_id, group, occlusion, rot_err_deg[, rot_err_sym_deg])
    rows (the symmetry-aware error the plain one where not given)."""
    write_samples(path, [Score(m, f, g, "", "035_power_drill", o, True, e, sym[0] if sym else e)
                         for m, f, g, o, e, *sym in rows])
    return path


def test_error_tail_reads_the_low_occlusion_cases_of_samples_csv(tmp_path):
    rows = [(0.05, 1.0), (0.1, 2.0), (0.15, 40.0), (0.19, 170.0), (0.5, 99.0), (-0.1, 3.0)]
    csv_path = samples_csv(tmp_path / "samples.csv",
                           [("pn", f"f{i}", "", o, e) for i, (o, e) in enumerate(rows)]
                           + [("dg", "f0", "", 0.05, 7.0)])
    script = [sys.executable, str(ROOT / "scripts/error_tail.py"), str(csv_path)]
    out = subprocess.run(script, capture_output=True, text=True, check=True)
    # five pn cases below O = 0.2 (the negative O clipped to 0): 1, 2, 3, 40, 170
    assert out.stdout.startswith("pn, low O: n 5, median 3.0, 90 % 118.0, over 30: 40.0 %, "
                                 "over 90: 20.0 %, over 150: 20.0 %")
    out = subprocess.run([*script, "--method", "dg"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("dg, low O: n 1, median 7.0,")
    out = subprocess.run([*script, "--bin", "moderate"], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("pn, moderate O: n 1, median 99.0, 90 % 99.0, over 30: 100.0 %, "
                                 "over 90: 100.0 %, over 150: 0.0 %")
    done = subprocess.run([*script, "--method", "dg", "--bin", "moderate"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and "no case with a pose at O >= 0.2" in done.stderr
    (tmp_path / "not.csv").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    for bad in ([*script, "--method", "yolo"], script[:2] + [str(tmp_path / "not.csv")]):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and done.stderr.startswith("error_tail: ")
        assert len(done.stderr.strip().splitlines()) == 1 and bad[2] in done.stderr


def test_paired_compare_pairs_two_samples_csv_by_case(tmp_path):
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
    sym = subprocess.run([sys.executable, str(ROOT / "scripts/paired_compare.py"),
                          str(tmp_path / "a_sym.csv"), str(tmp_path / "b.csv"), "--error",
                          "rot_err_sym_deg"], capture_output=True, text=True, check=True)
    assert "rot_err_sym_deg, degrees" in sym.stdout
    assert "| moderate | 1 | 0 / 0 | 1.00 | 4.00 | +3.00 [+3.00, +3.00] | 0 % |" in sym.stdout
    samples_csv(tmp_path / "c.csv", [("dg", "f0", "0.0", 0.1, 2.0)])
    samples_csv(tmp_path / "d.csv", [("dg", "f0", "0.0", 0.1, 2.0), ("dg", "f0", "0.0", 0.1, 3.0)])
    (tmp_path / "e.csv").write_text("method,occlusion,rot_err_deg\ndg,0.1,2.0\n")
    for other, message in (("c.csv", "not the same cases"), ("d.csv", "1 repeated"),
                           ("e.csv", "B " + str(tmp_path / "e.csv") + ": expected eval-run's")):
        bad = subprocess.run([sys.executable, str(ROOT / "scripts/paired_compare.py"),
                              str(tmp_path / "a.csv"), str(tmp_path / other)],
                             capture_output=True, text=True, cwd=ROOT)
        assert bad.returncode == 2 and message in bad.stderr
        assert "Traceback" not in bad.stderr


def test_screen_table_reads_each_run_against_the_reference_case_by_case(tmp_path):
    import math

    cases = [("f0", 0.1), ("f1", 0.3), ("f2", 0.7)]  # low, 0.2-0.5, moderate above 0.5
    for run, errors in (("dg", (2.0, 10.0, 20.0)), ("dg_k20", (1.0, 6.0, (30.0, 5.0))),
                        ("pn", (2.0, 10.0, 20.0)), ("miss", (1.0, math.inf, 30.0))):
        (tmp_path / run).mkdir()
        samples_csv(tmp_path / run / "samples.csv",
                    [(run, f, "", o, *(e if isinstance(e, tuple) else (e,)))
                     for (f, o), e in zip(cases, errors)])
    script = [sys.executable, str(ROOT / "scripts/screen_table.py"),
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
    sym = subprocess.run([*script[:4], "--error", "rot_err_sym_deg"], capture_output=True,
                         text=True, check=True)
    # dg_k20's f2 is 5 degrees off up to the symmetry: moderate (6 + 5) / 2, (-4 - 15) / 2
    assert sym.stdout.startswith("rot_err_sym_deg (deg).")
    assert ("| dg_k20 | 0 | 1.00 | 5.50 | 6.00 | -1.00 [-1.00, -1.00], 100 %, 1 | -9.50"
            in sym.stdout)
    # a reference that missed a case: counted in its line, and the case leaves every pair
    ref_miss = subprocess.run([*script[:2], str(tmp_path / "miss/samples.csv"),
                               str(tmp_path / "dg/samples.csv"), "--json",
                               str(tmp_path / "m.json")], capture_output=True, text=True,
                              check=True)
    assert "moderate 30.00 (n 2, 1 misses), 0.2-0.5 nan (n 1, 1 misses)." in ref_miss.stdout
    assert "| dg | 0 | 2.00 | 20.00 | - |" in ref_miss.stdout
    bins = json.loads((tmp_path / "m.json").read_text())["reference"]["bins"]
    assert bins[2] == {"label": "0.2-0.5", "n": 1, "misses": 1, "mean": None}
    (tmp_path / "short").mkdir()
    samples_csv(tmp_path / "short/samples.csv", [("x", "f0", "", 0.1, 1.0)])
    for bad, message in (([*script[:3], str(tmp_path / "short/samples.csv")],
                          "not the same cases (2 cases in one only)"),
                         ([*script, "--plot", str(tmp_path / "no/s.png")],
                          "--plot " + str(tmp_path / "no/s.png") + ": its folder does not exist")):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and message in done.stderr, done.stderr
        assert done.stderr.startswith("screen_table: ") and "Traceback" not in done.stderr


def test_occlusion_gap_compares_resting_occluders_with_natural_clutter_at_the_same_o(tmp_path):
    def scores(rows):  # (group, occluder, O, error)
        return [Score("pn", f"f{i}", g, occ, "035_power_drill", o, True, e, e)
                for i, (g, occ, o, e) in enumerate(rows)]
    sweep = tmp_path / "sweep.csv"
    write_samples(sweep, scores([
        ("O=0.00", "none", 0.0, 1.0),       # level 0: not a level of the table
        ("O=0.20", "resting", 0.21, 4.0), ("O=0.20", "resting", 0.19, 6.0),
        ("O=0.20", "resting", 0.30, 100.0),  # outside 0.2 +- 0.05
        ("O=0.20", "none", 0.20, 50.0),      # natural clutter reached the level: not resting
        ("O=0.40", "resting", 0.40, 9.0)]))
    test = tmp_path / "test.csv"
    write_samples(test, scores([("", "", 0.22, 2.0), ("", "", 0.18, 3.0), ("", "", 0.41, 3.0),
                                ("", "", 0.9, 99.0)]))
    script = [sys.executable, str(ROOT / "scripts/occlusion_gap.py")]
    out = subprocess.run([*script, "--pair", "pn", str(sweep), str(test), "--json",
                          str(tmp_path / "gap.json"), "--plot", str(tmp_path / "gap.png")],
                         capture_output=True, text=True, check=True)
    assert (tmp_path / "gap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| pn | 0.20 | 5.00 / 5.00 (2) | 2.50 / 2.50 (2) | +2.50 | 2.00 |" in out.stdout
    assert "| pn | 0.40 | 9.00 / 9.00 (1) | 3.00 / 3.00 (1) | +6.00 | 3.00 |" in out.stdout
    doc = json.loads((tmp_path / "gap.json").read_text())
    assert [(g["level"], g["sweep"]["n"], g["test"]["n"], g["ratio"]) for g in doc] == [
        (0.2, 2, 2, 2.0), (0.4, 1, 1, 3.0)]
    for bad, named in (([*script, "--pair", "pn", str(test), str(test)], str(test)),
                       ([*script, "--pair", "pn", str(sweep), str(tmp_path / "no.csv")], "no.csv"),
                       ([*script, "--pair", "pn", str(sweep), str(test), "--half-width", "0"],
                        "--half-width")):
        done = subprocess.run(bad, capture_output=True, text=True)
        assert done.returncode == 2 and done.stderr.startswith("occlusion_gap: "), done.stderr
        assert len(done.stderr.strip().splitlines()) == 1 and named in done.stderr


def test_plot_table1_draws_each_row_by_its_judged_error_beside_the_paper(tmp_path):
    import math

    sys.path.insert(0, str(ROOT / "scripts"))
    from plot_table1 import plot

    from eval.table1 import Table1Row, write_table

    common = dict(n_low=100, n_moderate=100, epochs=15, train_frames=20000, command="c")
    rows = [Table1Row("pn", "drill", "synthetic", 2.0, 10.0, **common),
            Table1Row("pn", "clamp", "synthetic", 90.0, 88.0, loss="symmetric", low_sym=3.0,
                      moderate_sym=12.0, **common),
            Table1Row("dg", "pitcher", "real-scan", 5.0, 30.0, **common)]
    panels = plot(rows, tmp_path / "t.png")
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    drill, clamp = panels["synthetic"]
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
    assert done.stdout.startswith("plot_table1: 3 rows")
    bad = subprocess.run([*script, "--out", str(tmp_path / "no" / "u.png")],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "--out" in bad.stderr and "Traceback" not in bad.stderr


def test_half_turn_finds_the_cases_whose_ends_are_swapped():
    sys.path.insert(0, str(ROOT / "scripts"))
    from half_turn import HALF_TURNS, half_turn_bins
    from scipy.spatial.transform import Rotation

    R_true = Rotation.random(8, random_state=1).as_matrix()
    wobble = Rotation.from_rotvec([0.0, 0.0, np.radians(5.0)]).as_matrix()
    # cases 0-2 (low O): right to 5 degrees; 3-4 (low O) and 5-7 (moderate): the half turn
    # about y, then the 5-degree wobble in the object frame
    R_pred = np.stack([R @ wobble if i < 3 else R @ HALF_TURNS["y"] @ wobble
                       for i, R in enumerate(R_true)])
    low, moderate = half_turn_bins(R_pred, R_true, np.array([0.1] * 5 + [0.5] * 3),
                                   HALF_TURNS["y"])
    assert (low.n, moderate.n) == (5, 3)
    assert low.nearer_turn == 0.4 and moderate.nearer_turn == 1.0
    assert low.mean_up_to_turn == pytest.approx(5.0) and moderate.median_up_to_turn == \
        pytest.approx(5.0)
    # a half turn composed with a 5-degree turn about a perpendicular axis is 180 degrees away
    assert moderate.median == pytest.approx(180.0, abs=1e-3)  # acos near -1
    assert low.median == pytest.approx(5.0)


def test_half_turn_runs_on_a_model_and_a_test_set(tiny_runs, drill80, tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "scripts/half_turn.py"), "--checkpoint",
                          str(tiny_runs["pn"]), "--data", str(drill80), "--object", "drill",
                          "--axis", "z"], capture_output=True, text=True, check=True, cwd=ROOT)
    rows = [line.split("|")[1:-1] for line in out.stdout.splitlines()
            if line.startswith("| low") or line.startswith("| moderate")]
    assert len(rows) == 2
    for _, _, mean, median, mean_turn, median_turn, share in rows:
        assert float(mean_turn) <= float(mean) and float(median_turn) <= float(median)
        assert 0 <= float(share.strip(" %")) <= 100
    # its errors as labelled are eval-run's, bin by bin
    from eval.cli import main as eval_main

    report = tmp_path / "report"
    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80), "--object",
                      "drill", "--out", str(report)]) == 0
    (method,) = json.loads((report / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    for label, n, mean, *_ in rows:
        assert int(n) == bins[label.strip()]["n"]
        assert abs(float(mean) - bins[label.strip()]["mean"]) <= 0.05
    bad = subprocess.run([sys.executable, str(ROOT / "scripts/half_turn.py"), "--checkpoint",
                          str(tiny_runs["pn"]), "--data", str(drill80), "--object", "banana"],
                         capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.startswith("half_turn: ")
    assert "Traceback" not in bad.stderr
    other = subprocess.run([sys.executable, str(ROOT / "scripts/half_turn.py"), "--checkpoint",
                            str(ROOT / "weights/pn_banana.pt"), "--data", str(drill80),
                            "--object", "drill"], capture_output=True, text=True, cwd=ROOT)
    assert other.returncode == 2 and "trained for 011_banana" in other.stderr


def test_half_turn_scores_a_registered_scan_as_eval_run_does(tiny_runs, scan_scenes, tmp_path):
    reg, data = scan_scenes
    args = [sys.executable, str(ROOT / "scripts/half_turn.py"), "--checkpoint",
            str(tiny_runs["pn"]), "--data", str(data), "--object", "drill"]
    bad = subprocess.run(args, capture_output=True, text=True, cwd=ROOT)
    # one line of error (the sample scan has no texture image: a warning before it)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines()[-1].startswith("half_turn: ")
    assert "object frame" in bad.stderr
    out = subprocess.run([*args, "--registration", str(reg), "--json", str(tmp_path / "t.json")],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    from eval.cli import main as eval_main

    assert eval_main([*args[2:], "--registration", str(reg), "--out", str(tmp_path / "r")]) == 0
    (method,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    turned = {b["label"]: b for b in json.loads((tmp_path / "t.json").read_text())["bins"]}
    assert "| low |" in out.stdout and set(turned) == {"low", "moderate"}
    assert all(b["n"] > 0 for b in turned.values())  # both bins compared
    for label, b in turned.items():
        assert b["n"] == bins[label]["n"]
        assert b["mean"] == pytest.approx(bins[label]["mean"], abs=1e-6)


def test_axis_twist_tells_turns_about_the_axis_from_tilts():
    sys.path.insert(0, str(ROOT / "scripts"))
    from axis_twist import AXES, twist_bins
    from scipy.spatial.transform import Rotation

    from eval.predictions import Predictions

    R_true = Rotation.random(7, random_state=4).as_matrix()
    # low O: a 2-degree tilt about x; moderate: 60 degrees about z (two: the axis kept), 160
    # about x (turned over), 40 about z then 50 about x (neither)
    errors = [("x", [2]), ("x", [2]), ("x", [2]), ("z", [60]), ("z", [60]), ("x", [160]),
              ("xz", [50, 40])]
    E = np.stack([Rotation.from_euler(a, d, degrees=True).as_matrix() for a, d in errors])
    made = Predictions(R_true @ E, R_true, np.array([0.1] * 3 + [0.6] * 4), np.array([0.9]))
    low, moderate = twist_bins("m", made, AXES["z"], tail=30.0)
    assert (low.n, low.misses, moderate.n, moderate.misses) == (3, 0, 4, 1)
    assert low.over_tail == 0.0 and np.isnan(low.tail_axis_kept)  # no tail case: no share
    assert low.mean_swing == pytest.approx(2.0) and low.mean_twist == pytest.approx(0.0, abs=1e-6)
    assert moderate.over_tail == 1.0 and moderate.tail_axis_kept == pytest.approx(2 / 4)
    assert moderate.tail_turned_over == pytest.approx(1 / 4)
    # the three not turned over: twists 60, 60, 40; swings 0, 0, 50
    assert moderate.tail_mean_twist == pytest.approx(160 / 3)
    assert moderate.tail_mean_swing == pytest.approx(50 / 3)


def test_axis_twist_runs_on_models_and_a_test_set(tiny_runs, drill80, tmp_path):
    args = [sys.executable, str(ROOT / "scripts/axis_twist.py"), "--data", str(drill80),
            "--object", "drill", "--checkpoint", str(tiny_runs["pn"]), "--checkpoint",
            str(tiny_runs["dg"])]
    out = subprocess.run([*args, "--json", str(tmp_path / "t.json"), "--plot",
                          str(tmp_path / "t.png")], capture_output=True, text=True, check=True,
                         cwd=ROOT)
    rows = json.loads((tmp_path / "t.json").read_text())["bins"]
    assert [(r["model"], r["label"]) for r in rows] == [
        (m, b) for m in ("pn", "dg") for b in ("low", "moderate")]  # eval-run's method names
    assert (tmp_path / "t.png").stat().st_size > 10_000 and out.stdout.count("| pn |") == 2
    from eval.cli import main as eval_main

    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80), "--object",
                      "drill", "--out", str(tmp_path / "r")]) == 0
    (method,) = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"].values()
    bins = {b["label"]: b for b in method["rot_err_deg"]["paper_bins"]}
    for r in rows[:2]:  # PN's rows: eval-run's n and mean
        assert r["n"] + r["misses"] == bins[r["label"]]["n"]
        assert r["mean_error"] == pytest.approx(bins[r["label"]]["mean"], abs=1e-6)
        assert max(r["mean_twist"], r["mean_swing"]) <= r["mean_error"] + 1e-9
        assert r["misses"] == bins[r["label"]]["no_output"]
    for flags, message in ((["--tail", "200"], "axis_twist: --tail 200"),
                           (["--plot", str(tmp_path / "t.pdf")], "axis_twist: --plot"),
                           (["--json", str(tmp_path)], "axis_twist: --json")):
        bad = subprocess.run([*args, *flags], capture_output=True, text=True, cwd=ROOT)
        assert bad.returncode == 2 and bad.stderr.startswith(message), flags
        assert "Traceback" not in bad.stderr


def test_segment_sizes_counts_what_the_shards_hold(drill80):
    import h5py

    out = subprocess.run([sys.executable, str(ROOT / "scripts/segment_sizes.py"), "--data",
                          str(drill80), "--object", "drill", "--points", "1500"],
                         capture_output=True, text=True, check=True, cwd=ROOT)
    rows = {line.split("|")[1].strip(): line.split("|")[2:-1]
            for line in out.stdout.splitlines() if line.startswith("| ")}
    # read the shards here with h5py alone: per target row, its stored point count and its O
    sizes, occlusion = [], []
    for shard in sorted(drill80.glob("shard-*.h5")):
        with h5py.File(shard, "r") as h5:
            t = h5["instances"]
            counts = np.diff(t["points_offsets"][:])
            keep = t["is_target"][:].astype(bool) & (counts > 0)
            sizes += list(counts[keep])
            occlusion += list(t["occlusion"][:][keep])
    sizes, low = np.array(sizes), np.clip(occlusion, 0, 1) < 0.2
    for label, sel in (("low", low), ("moderate", ~low)):
        n, median, _, under = rows[label]
        assert int(n) == sel.sum() and abs(float(median) - np.median(sizes[sel])) <= 0.5
        assert int(under.split()[0]) == np.count_nonzero(sizes[sel] < 1500)


def test_thickness_profile_of_a_box_and_a_cone():
    sys.path.insert(0, str(ROOT / "scripts"))
    import trimesh
    from thickness_profile import profiles

    box, _ = trimesh.sample.sample_surface(trimesh.creation.box((0.2, 0.04, 0.01)), 40000,
                                           seed=0)
    p = profiles(np.asarray(box))
    # a box 10 mm thick: every slice 10 mm thick (to the sampling), centred on y = 0
    assert np.allclose(p["slices"], 10.0, atol=0.2) and np.allclose(p["centreline"], 0, atol=1)
    assert np.allclose(p["-x end"], 10.0, atol=0.3) and len(p["+x end"]) == 6
    # a cone along +x (apex at +x): thinner slice by slice, its apex end thinner than its base
    cone = trimesh.creation.cone(0.03, 0.2)
    cone.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    pts, _ = trimesh.sample.sample_surface(cone, 40000, seed=0)
    p = profiles(np.asarray(pts))
    assert np.all(np.diff(p["slices"]) < 0)
    assert p["+x end"][0] < 5 < 55 < p["-x end"][0]


def run_steps(work: Path, steps: str) -> subprocess.CompletedProcess:
    """``steps`` run by bash in ``work`` with scripts/run_steps.sh sourced, BIN = this venv."""
    script = (f"set -uo pipefail; BIN={Path(sys.executable).parent}; "
              f"source {ROOT / 'scripts/run_steps.sh'}; {steps}")
    return subprocess.run(["bash", "-c", script], cwd=work, capture_output=True, text=True)


def test_run_steps_skip_what_is_done_resume_what_is_begun_and_go_on_after_a_failure(
        tmp_path, drill80):
    """The steps of scripts/table1.sh and table1_studies.sh on real tools: a second pass
    rewrites nothing, a run without DONE resumes from its last.pt (its first epoch kept as it
    was), and a failed step prints FAILED and the next one still runs."""
    tiny = "--batch-size 16 --points 64 --width 0.25 --workers 0"
    steps = (f"data ds --objects drill --frames 6 --frames-per-shard 3 --views-per-scene 3 "
             f"--distractors 2:3 --seed 0; train pn drill {drill80} run 1 {tiny}; "
             f"report run/last.pt {drill80} drill rep")
    first = run_steps(tmp_path, steps)
    assert first.returncode == 0, first.stderr
    assert "FAILED" not in first.stdout and first.stdout.count("=== ") == 1
    made = [tmp_path / p for p in ("ds/manifest.json", "run/DONE", "run/last.pt",
                                   "rep/metrics.json")]
    assert json.loads(made[0].read_text())["status"] == "complete"
    stamps = [p.stat().st_mtime_ns for p in made]

    again = run_steps(tmp_path, steps)
    assert again.returncode == 0 and again.stdout == "", again.stdout + again.stderr
    assert [p.stat().st_mtime_ns for p in made] == stamps

    epoch1 = (tmp_path / "run/metrics.csv").read_text().splitlines()[1]
    (tmp_path / "run/DONE").unlink()
    resumed = run_steps(tmp_path, f"train pn drill {drill80} run 2 {tiny}")
    assert resumed.returncode == 0 and "FAILED" not in resumed.stdout, resumed.stderr
    rows = (tmp_path / "run/metrics.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[1] == epoch1 and (tmp_path / "run/DONE").exists()

    failed = run_steps(tmp_path, f"train pn drill {tmp_path / 'none'} bad 1 {tiny}; "
                                 f"report bad/last.pt {drill80} drill badrep; echo next")
    assert "FAILED bad" in failed.stdout and "FAILED report badrep" in failed.stdout
    assert failed.stdout.rstrip().endswith("next") and not (tmp_path / "bad/DONE").exists()
    assert "Traceback" not in failed.stderr
