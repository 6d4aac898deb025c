"""Table 1's rows from the finished runs of scripts/table1.sh and
studies/14_real_drill/sensor_models.sh, and the released weights behind them.

For every run of ROWS whose ``last.pt`` has trained all its epochs: the weights file (``python
-m learn.weights``), eval-run of the float32 checkpoint and of the float16 file on the object's
held-out test set (``DATA/OBJ_test``), and for an object with registered-scan test scenes
(``DATA/OBJ_scan_test`` and ``DATA/scans/OBJ/NAME/registration.json``, as scripts/table1.sh
makes them) the "real-scan" row. The runs trained on structured-light depth by
studies/14_real_drill/sensor_models.sh (``pn_drill_sl`` on ``drill_sl_train``,
``pn_drill_scan_sl`` on ``drill_scan_sl_train`` of the registered scan) are in
``--sensor-work``'s ``runs/`` and their data in its ``data/`` (by default in --runs and --data);
each has one row, "synthetic", scored on the held-out structured-light frames ``drill_sl_test``,
its ``training`` naming the object
model and depth. The rows (the float32 figures, the file's path, sha256 and float16 figures,
the test set's digest) replace those of their key in --table, and the rows of runs not here
are kept (a warning names an object whose rows were scored on different test sets); from the
whole table, the table beside the paper's goes into --doc (docs/results.md) between its table1
markers (scripts/plot_table1.py draws it as a figure), and the float32 / float16 comparison
into --weights-doc between its precision markers. Rerunning redoes every finished run (cheap:
evaluation only, and an existing report or weights file newer than its model is reused).

    .venv/bin/python scripts/table1_rows.py --runs WORK/runs --data WORK/data \\
        [--sensor-work SENSOR_WORK]
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from dataclasses import dataclass, replace
from pathlib import Path

from eval.cli import main as eval_main
from eval.markdown import replace_section
from eval.table1 import (
    CLEAN,
    Table1Row,
    dataset_digest,
    judged,
    markdown,
    mixed_test_sets,
    read_table,
    row_from_report,
    upsert,
    write_table,
)
from learn.checkpoint import load_checkpoint
from learn.weights import WEIGHTS_DIR, export_weights, file_sha256

ROOT = Path(__file__).resolve().parents[1]
SCANS = {"drill": "035_power_drill", "banana": "011_banana"}


@dataclass(frozen=True)
class Spec:
    """One trained model of the table: its run folder is ARCH_OBJECT[_scan][_sl][_sym], trained
    on ``OBJECT[_scan][_sl]_train`` and tested on ``OBJECT[_sl]_test``: ``_scan`` for data of
    the registered scan (``assets="scan"``), ``_sl`` for structured-light depth
    (``depth="structured-light"``, a run of studies/14_real_drill/sensor_models.sh)."""

    arch: str
    object: str
    symmetric: bool = False
    depth: str | None = None   # the --depth-noise model of the data, None for clean depth
    assets: str | None = None  # "scan": the training data's object is the registered scan

    @property
    def variant(self) -> str:
        return f"{'_scan' if self.assets else ''}{'_sl' if self.depth else ''}"

    @property
    def stem(self) -> str:
        return f"{self.arch}_{self.object}{self.variant}{'_sym' if self.symmetric else ''}"

    @property
    def train_data(self) -> str:
        return f"{self.object}{self.variant}_train"

    @property
    def test_data(self) -> str:
        return f"{self.object}{'_sl' if self.depth else ''}_test"

    @property
    def training(self) -> str:
        """The row's ``training``: the object model and depth of its training data."""
        if self.depth is None:
            return CLEAN
        return f"{'registered scan' if self.assets else 'built-in'}, {self.depth}"

    def train_command(self) -> str:
        """The commands of the run: learn-train, after sim-generate for a depth model's data
        (studies/14_real_drill/sensor_models.sh)."""
        loss = " --loss symmetric" if self.symmetric else ""
        train = (f"learn-train --data data/{self.train_data} --object {self.object} "
                 f"--arch {self.arch} --epochs 15{loss} --out runs/{self.stem}")
        if self.depth is None:
            return train
        assets = f" --assets data/scans/{self.object}" if self.assets else ""
        return (f"sim-generate{assets} --objects {self.object} --frames 20000 --seed 0 "
                f"--depth-noise {self.depth} --out data/{self.train_data} && {train}")


ROWS = [Spec(a, o) for o in ("drill", "banana", "clamp", "pitcher") for a in ("pn", "dg")] + \
    [Spec(a, "clamp", True) for a in ("pn", "dg")] + \
    [Spec("pn", "drill", depth="structured-light", assets=a) for a in (None, "scan")]


def finished(run: Path) -> dict | None:
    """The run's last checkpoint when it has trained all its epochs, else None."""
    if not (run / "last.pt").is_file():
        return None
    ckpt = load_checkpoint(run / "last.pt")
    return ckpt if len(ckpt["history"]) >= ckpt["config"]["epochs"] else None


def newer(path: Path, than: Path) -> bool:
    return path.is_file() and path.stat().st_mtime >= than.stat().st_mtime


def evaluate(model: Path, data: Path, obj: str, out: Path, *extra: str) -> dict:
    """eval-run's metrics.json of ``model`` on ``data`` (reused when newer than the model)."""
    if newer(out / "metrics.json", model):
        return json.loads((out / "metrics.json").read_text())
    argv = ["--checkpoint", str(model), "--data", str(data), "--object", obj, "--out", str(out),
            *extra]
    if eval_main(argv) != 0:
        raise SystemExit(f"table1_rows: eval-run {shlex.join(argv)} failed")
    return json.loads((out / "metrics.json").read_text())


def label_of(metrics: dict) -> str:
    (label,) = metrics["methods"]
    return label


def rows_of(spec: Spec, ckpt: dict, runs: Path, data: Path, reports: Path, weights_dir: Path
            ) -> list[Table1Row]:
    """The spec's rows (synthetic, and for clean depth real-scan where there are scan scenes),
    each with its weights file and that file's own figures on the same test set."""
    weights, last = weights_dir / f"{spec.stem}.pt", runs / spec.stem / "last.pt"
    if not newer(weights, last):
        export_weights(last, data / spec.train_data, weights)
    resolved = weights.resolve()
    rel = str(resolved.relative_to(ROOT) if resolved.is_relative_to(ROOT) else resolved)
    sha = file_sha256(weights)
    frames = json.loads((data / spec.train_data / "manifest.json").read_text())["frames"]
    scan_reg = data / "scans" / spec.object / SCANS.get(spec.object, "-") / "registration.json"
    # a model of the registered scan on scenes of the built-in: both in the built-in's frame
    tests = [("synthetic", data / spec.test_data,
              ["--registration", str(scan_reg)] if spec.assets else [])]
    if (spec.depth is None and (data / f"{spec.object}_scan_test" / "manifest.json").is_file()
            and scan_reg.is_file()):
        tests.append(("real-scan", data / f"{spec.object}_scan_test",
                      ["--registration", str(scan_reg)]))
    rows = []
    for test, test_dir, extra in tests:
        out = reports / f"{spec.stem}_{test}"
        full = evaluate(runs / spec.stem / "last.pt", test_dir, spec.object, out, *extra)
        half = evaluate(weights, test_dir, spec.object, out.with_name(out.name + "_fp16"),
                        *extra)
        command = (f"{spec.train_command()} && eval-run --checkpoint runs/{spec.stem}/last.pt "
                   f"--data data/{test_dir.name} --object {spec.object}"
                   + (f" --registration data/scans/{spec.object}/{SCANS[spec.object]}/"
                      "registration.json" if extra else "")
                   + f" --out {out}")
        fp16_low, fp16_moderate = judged(row_from_report(half, label_of(half), ckpt, frames,
                                                         test, command, spec.training))
        digest = dataset_digest(json.loads((test_dir / "manifest.json").read_text()))
        rows.append(replace(row_from_report(full, label_of(full), ckpt, frames, test, command,
                                            spec.training),
                            weights=rel, sha256=sha, fp16_low=fp16_low,
                            fp16_moderate=fp16_moderate, test_digest=digest))
    return rows


def precision_table(rows: list[Table1Row]) -> str:
    """weights/README.md's float32 / float16 comparison: every row with a scored weights file
    (its size read from the file; a path relative to the repository). SystemExit naming a
    row's file when it is missing."""
    lines = ["| file | test | MB | float32: low / moderate (deg) | float16 file: low / moderate "
             "| difference |", "|---|---|---|---|---|---|"]
    for row in rows:
        (f_low, f_mod), (h_low, h_mod) = judged(row), (row.fp16_low, row.fp16_moderate)
        if row.weights is None or any(math.isnan(v) for v in (f_low, f_mod, h_low, h_mod)):
            continue
        path = ROOT / row.weights
        if not path.is_file():
            raise SystemExit(f"table1_rows: {row.object} {row.method} {row.test}: its weights "
                             f"file {row.weights} is missing (no table written)")
        size = path.stat().st_size / 1e6
        lines.append(f"| {row.weights} | {row.test} | {size:.2f} | {f_low:.3f} / {f_mod:.3f} "
                     f"| {h_low:.3f} / {h_mod:.3f} | {h_low - f_low:+.3f} / {h_mod - f_mod:+.3f} |")
    return "\n".join(lines)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", type=Path, required=True, help="the runs of scripts/table1.sh")
    p.add_argument("--data", type=Path, required=True, help="their data (OBJ_train, OBJ_test)")
    p.add_argument("--sensor-work", type=Path,
                   help="the work folder of studies/14_real_drill/sensor_models.sh: the "
                        "structured-light runs in its runs/, their data in its data/ (default: "
                        "--runs, --data)")
    p.add_argument("--reports", type=Path, default=Path("reports/table1"))
    p.add_argument("--table", type=Path, default=ROOT / "docs/results/table1.json")
    p.add_argument("--doc", type=Path, default=ROOT / "docs/results.md")
    p.add_argument("--weights", type=Path, default=WEIGHTS_DIR, help="where the files go")
    p.add_argument("--weights-doc", type=Path, default=WEIGHTS_DIR / "README.md")
    args = p.parse_args()
    rows = read_table(args.table)
    for spec in ROWS:
        runs, data = ((args.sensor_work / "runs", args.sensor_work / "data")
                      if spec.depth and args.sensor_work else (args.runs, args.data))
        ckpt = finished(runs / spec.stem)
        if ckpt is None:
            print(f"table1_rows: {spec.stem}: not finished, skipped", file=sys.stderr)
            continue
        for row in rows_of(spec, ckpt, runs, data, args.reports, args.weights):
            rows = upsert(rows, row)
    for line in mixed_test_sets(rows):
        print(f"table1_rows: warning: {line}", file=sys.stderr)
    write_table(args.table, rows)
    rows = read_table(args.table)  # the tables from the figures as stored (rounded)
    precision = precision_table(rows)
    replace_section(args.doc, markdown(rows), "<!-- table1:begin -->", "<!-- table1:end -->")
    replace_section(args.weights_doc, precision, "<!-- precision:begin -->",
                    "<!-- precision:end -->")
    print(f"table1_rows: {len(rows)} rows in {args.table}; tables in {args.doc} and "
          f"{args.weights_doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
