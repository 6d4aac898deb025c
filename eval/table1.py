"""Table 1 on our data: ``docs/results/table1.json``, one row per (method, object, test, loss).

A row is one eval-run report of one trained model, with what it was trained on:

    python -m eval.table1 add --table docs/results/table1.json --report reports/pn_drill \\
        --checkpoint runs/pn_drill/last.pt --method pn --test synthetic \\
        --train-data data/drill_train --command "learn-train ... && eval-run ..."
    python -m eval.table1 markdown docs/results/table1.json

``low`` / ``moderate`` are the mean rotation errors (degrees) of the paper's two bins (O < 0.2,
O >= 0.2; eval/binning.py), read from metrics.json by label (eval/paper_table.py's
``PaperCell``); ``moderate_under_half`` / ``n_moderate_under_half`` are the same mean and count
over 0.2 <= O < 0.5 only (the fine bins 0.2-0.3, 0.3-0.4, 0.4-0.5), of the error the goal is
judged on (below): the paper notes that O of
YCB-Video's test frames is mostly below 0.5, while our test sets reach O = 1, so this is the
part of our moderate bin its figures speak for (the goal stays the whole bin's). ``low_sym`` /
``moderate_sym`` are the symmetry-aware means (eval-run's ``rot_err_sym_deg``: the least error
over the object's symmetry group) for an object that declares one (the clamp's half turn), NaN
otherwise; a model trained with ``--loss symmetric`` answers any pose of the group, so its goal
is judged on them, and every other row's on the plain error, the paper's. ``fp16_low`` /
``fp16_moderate`` are the judged means of the row's shipped float16 weights file (``weights``)
on the same test set, NaN before there is one. ``test_digest`` names the test set's contents
(``dataset_digest``: its shards' sha256), None for rows from before it was recorded: the same
sim-generate command gives other data on another machine (docs/generating.md), so rows are
compared only on one digest (``mixed_test_sets``). ``epochs`` is
the number the checkpoint was trained for, ``train_frames`` the
frame count of its training set's manifest. Adding a row with the key of an existing one
replaces it, whole: its ``weights``, ``sha256`` and float16 fields go too, since the new
model is not the shipped file (``scripts/table1_rows.py`` writes its own). ``markdown``
renders the table beside the paper's +gt rows (PAPER_TABLE1), with each row's goal: at or
under the paper's row for its object and method.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from eval.paper_table import OBJECTS, PAPER_TABLE1, PaperCell

SCHEMA = "rotsim.table1/1"
TESTS = ("synthetic", "real-scan")


class Table1Error(ValueError):
    """A report, checkpoint or table that cannot make a Table 1 row."""


FLOAT_FIELDS = ("low", "moderate", "moderate_under_half", "low_sym", "moderate_sym",
                "fp16_low", "fp16_moderate")


@dataclass(frozen=True)
class Table1Row:
    """One result: mean rotation errors (degrees) at low / moderate O and what produced them."""

    method: str          # "pn" or "dg"
    object: str          # Table 1's column: "drill", "banana", "clamp", "pitcher"
    test: str            # "synthetic" or "real-scan"
    low: float
    moderate: float
    n_low: int
    n_moderate: int
    epochs: int
    train_frames: int
    command: str
    moderate_under_half: float = math.nan  # the judged error's mean over 0.2 <= O < 0.5
    n_moderate_under_half: int = 0
    loss: str = "geodesic"       # the training loss: "geodesic" (the paper's) or "symmetric"
    low_sym: float = math.nan    # symmetry-aware means, for an object with a declared symmetry
    moderate_sym: float = math.nan
    weights: str | None = None   # the shipped file's path in the repository (weights/README.md)
    sha256: str | None = None    # of that file
    fp16_low: float = math.nan   # the judged means of that file on the same test set
    fp16_moderate: float = math.nan
    test_digest: str | None = None  # dataset_digest of the test set scored

    @property
    def key(self) -> tuple[str, str, str, str]:
        return self.method, self.object, self.test, self.loss

    def to_json(self) -> dict:
        d = asdict(self)
        for name in FLOAT_FIELDS:  # NaN (empty) is not JSON
            d[name] = None if math.isnan(d[name]) else round(d[name], 3)
        return d

    @classmethod
    def from_json(cls, d: dict) -> Table1Row:
        known = {f.name for f in fields(cls)}
        optional = {"loss", "weights", "sha256", "moderate_under_half", "n_moderate_under_half",
                    "low_sym", "moderate_sym", "fp16_low", "fp16_moderate", "test_digest"}
        missing = sorted(known - set(d) - optional)
        if missing:
            raise Table1Error(f"a table row lacks {', '.join(missing)}")
        values = {k: v for k, v in d.items() if k in known}
        for name in FLOAT_FIELDS:
            if name in values:
                values[name] = math.nan if values[name] is None else float(values[name])
        return cls(**values)


def column_of(object_name: str) -> str:
    """Table 1's column for a YCB name (``035_power_drill`` -> ``drill``); the pitcher base,
    left out of the paper's table, is ``pitcher``."""
    names = {**{v: k for k, v in OBJECTS.items()}, "019_pitcher_base": "pitcher"}
    if object_name not in names:
        raise Table1Error(f"object {object_name!r} is not one of Table 1's "
                          f"({', '.join(names)})")
    return names[object_name]


def row_from_report(metrics: dict, method: str, checkpoint: dict, train_frames: int,
                    test: str, command: str) -> Table1Row:
    """The row of ``method`` in one eval-run ``metrics`` (metrics.json) for a model trained by
    ``checkpoint`` (learn-train's payload: its ``config`` and ``history``)."""
    if test not in TESTS:
        raise Table1Error(f"--test {test!r}: expected one of {', '.join(TESTS)}")
    if method not in metrics["methods"]:
        raise Table1Error(f"--method {method!r}: the report scores "
                          f"{', '.join(metrics['methods'])}")
    errors = metrics["methods"][method]["rot_err_deg"]
    low, moderate = (PaperCell.of(errors["paper_bins"], label) for label in ("low", "moderate"))
    sym = metrics["methods"][method].get("rot_err_sym_deg")
    low_sym, moderate_sym = ((PaperCell.of(sym["paper_bins"], label).mean for label in
                              ("low", "moderate")) if sym else (math.nan, math.nan))
    config = checkpoint["config"]
    judged_errors = sym if sym and config["loss"] == "symmetric" else errors
    under_half = pooled(judged_errors["fine_bins"], ("0.2-0.3", "0.3-0.4", "0.4-0.5"))
    return Table1Row(method=config["arch"], object=column_of(metrics["object"]["name"]),
                     test=test, low=low.mean, moderate=moderate.mean, n_low=low.n,
                     n_moderate=moderate.n, moderate_under_half=under_half.mean,
                     n_moderate_under_half=under_half.n, epochs=len(checkpoint["history"]),
                     train_frames=int(train_frames), command=command, loss=config["loss"],
                     low_sym=low_sym, moderate_sym=moderate_sym)


def pooled(fine_bins: list[dict], labels: tuple[str, ...]) -> PaperCell:
    """The bins ``labels`` of metrics.json's ``fine_bins`` together: n counts every case, the
    mean is over the cases with a pose (each bin's mean weighted by its n less its misses,
    ``no_output``), as eval-run's own means are."""
    chosen = [b for b in fine_bins if b["label"] in labels]
    if len(chosen) != len(labels):
        raise KeyError(f"fine bins {', '.join(labels)}: not all in metrics.json")
    posed = [(b["n"] - b.get("no_output", 0), b["mean"]) for b in chosen]
    with_pose = sum(k for k, _ in posed)
    return PaperCell(sum(int(b["n"]) for b in chosen),
                     sum(k * m for k, m in posed if k) / with_pose if with_pose else math.nan)


def dataset_digest(manifest: dict) -> str:
    """A sim-generate dataset's contents in 16 hex digits: the sha256 over its shards' names and
    sha256 (manifest.json's ``shards``), which differ when the same command ran on another
    machine."""
    text = "\n".join(f"{s['name']} {s['sha256']}" for s in manifest["shards"])
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def mixed_test_sets(rows: list[Table1Row]) -> list[str]:
    """One line for each (object, test) whose rows were scored on different test sets: their
    digests differ, or a row without a digest has other bin counts than one with."""
    lines = []
    for obj, test in sorted({(r.object, r.test) for r in rows}):
        group = [r for r in rows if (r.object, r.test) == (obj, test)]
        digests = {r.test_digest for r in group} - {None}
        counts = {(r.n_low, r.n_moderate) for r in group}
        if len(digests) > 1 or len(counts) > 1:
            lines.append(f"{obj} {test}: rows scored on different test sets (" + ", ".join(
                f"{r.method} {r.loss}: n {r.n_low} / {r.n_moderate}, "
                f"{r.test_digest or 'no digest'}" for r in group) + ")")
    return lines


def read_table(path: Path) -> list[Table1Row]:
    """The rows of a table file; none when it does not exist yet."""
    if not path.exists():
        return []
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise Table1Error(f"{path}: not JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise Table1Error(f"{path}: expected a {SCHEMA} table")
    return [Table1Row.from_json(r) for r in doc["rows"]]


def upsert(rows: list[Table1Row], row: Table1Row) -> list[Table1Row]:
    """``rows`` with ``row`` in place of the one of its key (or added), in a stable order:
    object as in the paper, then test, method, loss."""
    order = [*OBJECTS, "pitcher"]
    kept = [r for r in rows if r.key != row.key] + [row]
    return sorted(kept, key=lambda r: (order.index(r.object), TESTS.index(r.test), r.method,
                                       r.loss))


def write_table(path: Path, rows: list[Table1Row]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"schema": SCHEMA, "units": "degrees (mean rotation error)",
           "bins": {"low": "O < 0.2", "moderate": "O >= 0.2"},
           "rows": [r.to_json() for r in rows]}
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(path)


def paper_cell(row: Table1Row) -> tuple[float, float] | None:
    """The paper's +gt (low, moderate) for the row's object and method, if it has one."""
    return PAPER_TABLE1[f"{row.method.upper()}+gt"].get(row.object)


def judged(row: Table1Row) -> tuple[float, float]:
    """The (low, moderate) the goal is judged on: the symmetry-aware means for a model trained
    with the symmetric loss, the plain ones (the paper's) otherwise."""
    return (row.low_sym, row.moderate_sym) if row.loss == "symmetric" else (row.low, row.moderate)


def goal(row: Table1Row) -> str:
    """``met`` when both judged figures (``judged``) are at or under the paper's row, else which
    is not."""
    paper = paper_cell(row)
    if paper is None:
        return "no paper row"
    low, moderate = judged(row)
    over = [name for name, ours, theirs in (("low", low, paper[0]),
                                            ("moderate", moderate, paper[1]))
            if not ours <= theirs]  # an empty bin (NaN) does not meet its goal
    return "met" if not over else "not met (" + ", ".join(over) + ")"


def _cell(value: float, n: int) -> str:
    return "-" if n == 0 or math.isnan(value) else f"{value:.1f}"


def markdown(rows: list[Table1Row]) -> str:
    """The table: each row with the paper's figure for its object and method beside it."""
    lines = ["| object | method | loss | test | ours: low / moderate (deg) "
             "| symmetry-aware: low / moderate | n low / moderate "
             "| paper +gt: low / moderate | goal | judged moderate, O < 0.5 only (n) | epochs "
             "| train frames |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        paper = paper_cell(r)
        lines.append(
            f"| {r.object} | {r.method.upper()} | {r.loss} | {r.test} "
            f"| {_cell(r.low, r.n_low)} / {_cell(r.moderate, r.n_moderate)} "
            f"| {_cell(r.low_sym, r.n_low)} / {_cell(r.moderate_sym, r.n_moderate)} "
            f"| {r.n_low} / {r.n_moderate} "
            f"| {'-' if paper is None else f'{paper[0]:g} / {paper[1]:g}'} | {goal(r)} "
            f"| {_cell(r.moderate_under_half, r.n_moderate_under_half)} "
            f"({r.n_moderate_under_half}) | {r.epochs} | {r.train_frames:,} |")
    return "\n".join(lines)


def _add(args: argparse.Namespace) -> None:
    from learn.checkpoint import load_checkpoint  # torch only for this command

    report = Path(args.report) / "metrics.json"
    try:
        metrics = json.loads(report.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise Table1Error(f"--report {args.report}: expected eval-run's metrics.json "
                          f"({exc.__class__.__name__})") from exc
    manifest = Path(args.train_data) / "manifest.json"
    try:
        frames = json.loads(manifest.read_text())["frames"]
    except (OSError, json.JSONDecodeError, KeyError) as exc:
        raise Table1Error(f"--train-data {args.train_data}: expected a sim-generate dataset "
                          f"with manifest.json ({exc.__class__.__name__})") from exc
    row = row_from_report(metrics, args.method, load_checkpoint(args.checkpoint), frames,
                          args.test, args.command)
    table = Path(args.table)
    write_table(table, upsert(read_table(table), row))
    print(f"eval.table1: {row.method} {row.object} {row.test} ({row.loss}): "
          f"{row.low:.1f} / {row.moderate:.1f} deg (n = {row.n_low} / {row.n_moderate}) "
          f"-> {table}")


def main(argv: list[str] | None = None) -> int:
    from learn.checkpoint import CheckpointError

    p = argparse.ArgumentParser(prog="python -m eval.table1", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command_name", required=True)
    add = sub.add_parser("add", help="add the row of one report (or replace its key's row, "
                                     "weights fields included)")
    add.add_argument("--table", required=True, help="the table (docs/results/table1.json)")
    add.add_argument("--report", required=True, help="an eval-run --out folder")
    add.add_argument("--checkpoint", required=True, help="the checkpoint the report scored")
    add.add_argument("--method", required=True, help="the report's method label (pn, dg)")
    add.add_argument("--test", required=True, choices=TESTS)
    add.add_argument("--train-data", required=True, help="the checkpoint's training set")
    add.add_argument("--command", required=True, help="the commands that made the row")
    show = sub.add_parser("markdown", help="print the table as Markdown")
    show.add_argument("table")
    args = p.parse_args(argv)
    try:
        if args.command_name == "add":
            _add(args)
        else:
            print(markdown(read_table(Path(args.table))))
    except (Table1Error, CheckpointError, KeyError) as exc:
        print(f"eval.table1: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
