"""scripts/table1_rows.py: Table 1's rows, the weights files behind them and the tables they
fill."""

import json
import subprocess
import sys
from pathlib import Path

from tests.helpers import ROOT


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
              "--doc", str(doc), "--weights", str(tmp_path / "w"), "--weights-doc", str(wdoc)]
    out = subprocess.run(script, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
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
    assert "old" not in text and text.endswith("rest\n") and "| PN | drill | geodesic |" in text
    assert "| PN | banana | geodesic |" in text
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


def test_the_structured_light_runs_of_the_sensor_work_folder_get_rows_of_their_own(
        tmp_path, drill80, tiny_runs):
    """A finished tiny PN run as runs/pn_drill of --runs and as runs/pn_drill_sl of
    --sensor-work, drill80 standing in for both folders' data: the structured-light row is one
    of its own after the clean-depth one, with its training, its weights file pn_drill_sl.pt,
    the commands of studies/14_real_drill/sensor_models.sh and its test set drill_sl_test;
    the scan's unfinished run is skipped, and the Markdown names the training after the object."""
    import shutil

    sys.path.insert(0, str(ROOT / "scripts"))
    from table1_rows import Spec

    from eval.table1 import CLEAN

    work, sensor = tmp_path / "work", tmp_path / "sensor"
    for folder, stem, names in ((work, "pn_drill", ("drill_train", "drill_test")),
                                (sensor, "pn_drill_sl", ("drill_sl_train", "drill_sl_test"))):
        (folder / "runs" / stem).mkdir(parents=True)
        shutil.copy(tiny_runs["pn"], folder / "runs" / stem / "last.pt")
        (folder / "data").mkdir()
        for name in names:
            (folder / "data" / name).symlink_to(drill80)
    doc, wdoc, table = tmp_path / "results.md", tmp_path / "weights.md", tmp_path / "t.json"
    doc.write_text("<!-- table1:begin -->\n<!-- table1:end -->\n")
    wdoc.write_text("<!-- precision:begin -->\n<!-- precision:end -->\n")
    reports = tmp_path / "reports"
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts/table1_rows.py"), "--runs", str(work / "runs"),
         "--data", str(work / "data"), "--sensor-work", str(sensor), "--reports", str(reports),
         "--table", str(table), "--doc", str(doc), "--weights", str(tmp_path / "w"),
         "--weights-doc", str(wdoc)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "pn_drill_scan_sl: not finished, skipped" in out.stderr
    assert "warning" not in out.stderr
    clean, sl = json.loads(table.read_text())["rows"]
    assert (clean["training"], sl["training"]) == (CLEAN, "built-in, structured-light")
    assert (sl["method"], sl["object"], sl["test"]) == ("pn", "drill", "synthetic")
    assert Path(sl["weights"]) == tmp_path / "w" / "pn_drill_sl.pt" != Path(clean["weights"])
    assert sl["command"] == (
        "sim-generate --objects drill --frames 20000 --seed 0 --depth-noise structured-light "
        "--out data/drill_sl_train && learn-train --data data/drill_sl_train --object drill "
        "--arch pn --epochs 15 --out runs/pn_drill_sl && eval-run --checkpoint "
        "runs/pn_drill_sl/last.pt --data data/drill_sl_test --object drill "
        f"--out {reports / 'pn_drill_sl_synthetic'}")
    text = doc.read_text()
    assert "| PN | drill | geodesic |" in text
    assert "| PN | drill (built-in, structured-light) | geodesic |" in text
    assert f"| {sl['weights']} | synthetic |" in wdoc.read_text()
    scan = Spec("pn", "drill", depth="structured-light", assets="scan")
    assert (scan.stem, scan.train_data, scan.test_data, scan.training) == (
        "pn_drill_scan_sl", "drill_scan_sl_train", "drill_sl_test",
        "registered scan, structured-light")
    assert scan.train_command().startswith(
        "sim-generate --assets data/scans/drill --objects drill --frames 20000 --seed 0 "
        "--depth-noise structured-light --out data/drill_scan_sl_train && learn-train --data "
        "data/drill_scan_sl_train ")
