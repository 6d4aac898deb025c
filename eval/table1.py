"""Table 1 of Gao et al. on our data, beside the paper's figures.

Table 1 of the paper (docs/design.md, "Table 1 of the paper"): the mean rotation error in
degrees on the YCB-Video keyframes, low (O < 0.2) / moderate (O >= 0.2) occlusion, per object
(PAPER_TABLE1; it has no pitcher). Ours is ``docs/results/table1.json``: one row per (method,
object, test, loss, training), each an eval-run report of one trained model with what it was
trained on.

    python -m eval.table1 add --table docs/results/table1.json --report reports/pn_drill \\
        --checkpoint runs/pn_drill/last.pt --method pn --test synthetic \\
        --train-data data/drill_train --command "learn-train ... && eval-run ..." \\
        [--training "built-in, structured-light"]
    python -m eval.table1 markdown docs/results/table1.json
    python -m eval.table1 paper reports/drill/metrics.json [more metrics.json ...]

``add`` reads the row from a report's metrics.json: ``low`` / ``moderate`` are the means of the
paper's two bins (eval/binning.py, read by label); ``moderate_under_half`` / ``n_...`` the mean
and count over 0.2 <= O < 0.5 only (the fine bins 0.2-0.3, 0.3-0.4, 0.4-0.5) of the judged
error: the paper notes that O of YCB-Video's test frames is mostly below 0.5, while our test
sets reach O = 1, so this is the part of our moderate bin its figures speak for. ``low_sym`` /
``moderate_sym`` are the symmetry-aware means (eval-run's ``rot_err_sym_deg``, the least error
over the object's symmetry group) for an object that declares one (the clamp's half turn), NaN
otherwise; a model trained with ``--loss symmetric`` answers any pose of the group, so it is
judged on them, every other row on the plain error, the paper's (``judged``). ``fp16_low`` /
``fp16_moderate`` are the judged means of the row's shipped float16 weights file
(``weights``) on the same test set, NaN before there is one. ``test_digest`` names the test
set's contents (``dataset_digest``: its shards' sha256), None for rows from before it was
recorded: the same sim-generate command gives other data on another machine
(docs/generating.md), so rows are compared only on one digest (``mixed_test_sets``).
``epochs`` is the number the checkpoint was trained for, ``train_frames`` the frame count of
its training set's manifest, ``training`` its training data's object model and depth (one of
``TRAINING``; ``CLEAN`` for a row written before the field): a model trained on frames of a
depth model (studies/14_real_drill/sensor_models.sh) is scored on synthetic test frames of
that depth, so test sets are compared per depth. Adding a row with the key of an existing one
replaces it, whole: its ``weights``, ``sha256`` and float16 fields go too, since the new model
is not the shipped file (``scripts/table1_rows.py`` writes its own).

``markdown`` prints one table per test of every row of the file, each beside the paper's +gt
row of its object and method. ``paper`` prints eval-run reports in the paper's own layout: its
rows first, then one row per method of each report in the column of the report's object.
Errors are one line naming the file or flag (exit 2).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass, fields
from pathlib import Path

#: Table 1's columns: the paper's three objects
OBJECTS = {"banana": "011_banana", "drill": "035_power_drill", "clamp": "052_extra_large_clamp"}
PAPER_TABLE1 = {  # method -> column -> (low, moderate), degrees, YCB-Video keyframes
    "PN+gt": {"banana": (9.9, 5.7), "drill": (6.5, 13.0), "clamp": (11.2, 5.7)},
    "DG+gt": {"banana": (7.1, 9.8), "drill": (4.3, 2.6), "clamp": (34.1, 68.2)},
    "PoseCNN+ICP": {"banana": (56.5, 7.1), "drill": (6.9, 44.1), "clamp": (115.5, 140.5)},
}
#: our rows' objects: Table 1's, and the pitcher base, the paper's fourth object
ROW_OBJECTS = {**OBJECTS, "pitcher": "019_pitcher_base"}
SCHEMA = "rotsim.table1/1"
#: the test sets: our held-out frames, scenes of the registered scan, the shipped benchmark
#: (sim/bench/definition.py; its rows' ``test_digest`` is its label, NAME@DIGEST)
TESTS = ("synthetic", "real-scan", "rotsim-occ-v1")
#: a row's training data: the object's model, then the depth
#: (studies/14_real_drill/sensor_models.sh)
CLEAN_DEPTH = "clean depth"
CLEAN = f"built-in, {CLEAN_DEPTH}"
TRAINING = (CLEAN, "built-in, structured-light", "registered scan, structured-light")
FLOAT_FIELDS = ("low", "moderate", "moderate_under_half", "low_sym", "moderate_sym",
                "fp16_low", "fp16_moderate")


class Table1Error(ValueError):
    """A report, checkpoint or table that cannot make Table 1: names the file or flag."""


@dataclass(frozen=True)
class PaperCell:
    """One of Table 1's numbers: the mean error (degrees) of a bin and its n."""

    n: int
    mean: float

    @classmethod
    def of(cls, paper_bins: list[dict], label: str) -> PaperCell:
        """The bin ``label`` of metrics.json's ``paper_bins`` (by label, not position; only n
        and mean are read, so reports of any version do)."""
        b = next((b for b in paper_bins if b["label"] == label), None)
        if b is None:
            raise Table1Error(f"paper bin {label!r} missing from metrics.json")
        return cls(int(b["n"]), float(b["mean"]))

    def __str__(self) -> str:
        return "-" if self.n == 0 else f"{self.mean:.1f}"


@dataclass(frozen=True)
class Table1Row:
    """One result: mean rotation errors (degrees) at low / moderate O and what produced them."""

    method: str          # "pn" or "dg"
    object: str          # a key of ROW_OBJECTS: "drill", "banana", "clamp", "pitcher"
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
    training: str = CLEAN        # the training data's object model and depth: one of TRAINING

    def __post_init__(self) -> None:
        if self.training not in TRAINING:
            raise Table1Error(f"training {self.training!r}: expected one of "
                              f"{'; '.join(TRAINING)}")

    @property
    def key(self) -> tuple[str, str, str, str, str]:
        return self.method, self.object, self.test, self.loss, self.training

    @property
    def depth(self) -> str:
        """The training data's depth (``training`` after its comma), which is also that of
        the row's synthetic test set: "clean depth", "structured-light"."""
        return self.training.rsplit(", ", 1)[-1]

    def to_json(self) -> dict:
        d = asdict(self)
        for name in FLOAT_FIELDS:  # NaN (empty) is not JSON
            d[name] = None if math.isnan(d[name]) else round(d[name], 3)
        return d

    @classmethod
    def from_json(cls, d: dict) -> Table1Row:
        known = {f.name for f in fields(cls)}
        optional = {"loss", "weights", "sha256", "moderate_under_half", "n_moderate_under_half",
                    "low_sym", "moderate_sym", "fp16_low", "fp16_moderate", "test_digest",
                    "training"}
        missing = sorted(known - set(d) - optional)
        if missing:
            raise Table1Error(f"a table row lacks {', '.join(missing)}")
        values = {k: v for k, v in d.items() if k in known}
        for name in FLOAT_FIELDS:
            if name in values:
                values[name] = math.nan if values[name] is None else float(values[name])
        return cls(**values)


def read_metrics(path: str | Path, name: str | None = None) -> dict:
    """eval-run's metrics.json at ``path``; Table1Error naming it (``name``, default the path)
    when it cannot be read or is not one."""
    name = str(path) if name is None else name
    try:
        metrics = json.loads(Path(path).read_text())
        str(metrics["object"]["name"])
        dict(metrics["methods"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise Table1Error(f"{name}: expected eval-run's metrics.json "
                          f"({exc.__class__.__name__})") from None
    return metrics


def column_of(object_name: str, columns: dict[str, str] = ROW_OBJECTS) -> str:
    """The column (a key of ``columns``) of a YCB name: ``035_power_drill`` -> ``drill``."""
    for column, name in columns.items():
        if name == object_name:
            return column
    raise Table1Error(f"object {object_name!r} is not in Table 1 (expected one of "
                      f"{', '.join(columns.values())})")


def paper_bins(method: dict, error: str = "rot_err_deg") -> tuple[PaperCell, PaperCell]:
    """The (low, moderate) cells of one method of a metrics.json, of the error ``error``."""
    bins = method[error]["paper_bins"]
    return PaperCell.of(bins, "low"), PaperCell.of(bins, "moderate")


def row_from_report(metrics: dict, method: str, checkpoint: dict, train_frames: int,
                    test: str, command: str, training: str = CLEAN) -> Table1Row:
    """The row of ``method`` in one eval-run ``metrics`` (metrics.json) for a model trained by
    ``checkpoint`` (learn-train's payload: its ``config`` and ``history``) on data of
    ``training`` (one of TRAINING)."""
    if test not in TESTS:
        raise Table1Error(f"--test {test!r}: expected one of {', '.join(TESTS)}")
    if method not in metrics["methods"]:
        raise Table1Error(f"--method {method!r}: the report scores "
                          f"{', '.join(metrics['methods'])}")
    scored = metrics["methods"][method]
    low, moderate = paper_bins(scored)
    sym = scored.get("rot_err_sym_deg")
    low_sym, moderate_sym = ((c.mean for c in paper_bins(scored, "rot_err_sym_deg")) if sym
                             else (math.nan, math.nan))
    config = checkpoint["config"]
    judged_errors = sym if sym and config["loss"] == "symmetric" else scored["rot_err_deg"]
    under_half = pooled(judged_errors["fine_bins"], ("0.2-0.3", "0.3-0.4", "0.4-0.5"))
    return Table1Row(method=config["arch"], object=column_of(metrics["object"]["name"]),
                     test=test, low=low.mean, moderate=moderate.mean, n_low=low.n,
                     n_moderate=moderate.n, moderate_under_half=under_half.mean,
                     n_moderate_under_half=under_half.n, epochs=len(checkpoint["history"]),
                     train_frames=int(train_frames), command=command, loss=config["loss"],
                     low_sym=low_sym, moderate_sym=moderate_sym, training=training)


def pooled(fine_bins: list[dict], labels: tuple[str, ...]) -> PaperCell:
    """The bins ``labels`` of metrics.json's ``fine_bins`` together: n counts every case, the
    mean is over the cases with a pose (each bin's mean weighted by its n less its misses,
    ``no_output``), as eval-run's own means are."""
    chosen = [b for b in fine_bins if b["label"] in labels]
    if len(chosen) != len(labels):
        raise Table1Error(f"fine bins {', '.join(labels)}: not all in metrics.json")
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
    """One line for each (object, test, depth) whose rows were scored on different test sets:
    their digests differ, or a row without a digest has other bin counts than one with."""
    lines = []
    for obj, test, depth in sorted({(r.object, r.test, r.depth) for r in rows}):
        group = [r for r in rows if (r.object, r.test, r.depth) == (obj, test, depth)]
        digests = {r.test_digest for r in group} - {None}
        counts = {(r.n_low, r.n_moderate) for r in group}
        if len(digests) > 1 or len(counts) > 1:
            where = "" if depth == CLEAN_DEPTH else f" ({depth})"
            lines.append(f"{obj} {test}{where}: rows scored on different test sets (" + ", ".join(
                f"{r.method} {r.loss}{'' if r.training == CLEAN else f' ({r.training})'}: "
                f"n {r.n_low} / {r.n_moderate}, {r.test_digest or 'no digest'}"
                for r in group) + ")")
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


def row_order(row: Table1Row) -> tuple:
    """The table's order: object as in the paper (the pitcher last), then test, training (the
    clean-depth rows first), method, loss."""
    return (list(ROW_OBJECTS).index(row.object), TESTS.index(row.test),
            TRAINING.index(row.training), row.method, row.loss)


def upsert(rows: list[Table1Row], row: Table1Row) -> list[Table1Row]:
    """``rows`` with ``row`` in place of the one of its key (or added), in ``row_order``."""
    return sorted([r for r in rows if r.key != row.key] + [row], key=row_order)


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
    """The (low, moderate) the row is judged on: the symmetry-aware means for a model trained
    with the symmetric loss, the plain ones (the paper's) otherwise."""
    return (row.low_sym, row.moderate_sym) if row.loss == "symmetric" else (row.low, row.moderate)


def _degrees(value: float, n: int) -> str:
    return "-" if n == 0 or math.isnan(value) else f"{value:.1f}"


def markdown(rows: list[Table1Row]) -> str:
    """Per test, a table of its rows (in ``row_order``): the judged mean errors at low O, at
    0.2 <= O < 0.5 and over all O >= 0.2, the training, and the paper's +gt row beside them.
    A row trained on other data than the built-in's clean depth has it in brackets after its
    object, and a note below says so."""
    out = []
    for test in TESTS:
        chosen = sorted((r for r in rows if r.test == test), key=row_order)
        if not chosen:
            continue
        out += [f"**{test}** test: mean rotation error (degrees)", "",
                "| method | object | loss | low, O < 0.2 | moderate, 0.2 <= O < 0.5 "
                "| moderate, O >= 0.2 | train frames | epochs | paper +gt: low / moderate |",
                "|---|---|---|---:|---:|---:|---:|---:|---|"]
        for r in chosen:
            low, moderate = judged(r)
            paper = paper_cell(r)
            trained = "" if r.training == CLEAN else f" ({r.training})"
            out.append(f"| {r.method.upper()} | {r.object}{trained} | {r.loss} "
                       f"| {_degrees(low, r.n_low)} "
                       f"| {_degrees(r.moderate_under_half, r.n_moderate_under_half)} "
                       f"| {_degrees(moderate, r.n_moderate)} | {r.train_frames:,} | {r.epochs} "
                       f"| {'-' if paper is None else f'{paper[0]:g} / {paper[1]:g}'} |")
        if any(r.loss == "symmetric" for r in chosen):
            out += ["", "A model trained with the symmetric loss is scored on the symmetry-aware "
                        "error (the least over its object's symmetry group)."]
        if any(r.training != CLEAN for r in chosen):
            out += ["", "A row with its training in brackets was trained on frames of that "
                        "object model and depth model (studies/14_real_drill/sensor_models.sh) "
                        "and is scored on held-out frames of that depth; the others on clean "
                        "depth of the built-in objects."]
        out.append("")
    return "\n".join(out).rstrip("\n")


def report_rows(metrics: dict) -> list[tuple[str, dict[str, str]]]:
    """(row label, {column: "low / moderate"}) for every method of one eval-run report."""
    column = column_of(metrics["object"]["name"], OBJECTS)
    rows = []
    for method, scored in metrics["methods"].items():
        low, moderate = paper_bins(scored)
        rows.append((f"{method.upper()} (ours; {metrics.get('test_data', '?')}; "
                     f"n = {low.n} / {moderate.n})", {column: f"{low} / {moderate}"}))
    return rows


def paper_layout(reports: list[dict]) -> str:
    """Table 1's rows, then those of ``reports``, as one Markdown table in the paper's layout
    (mean degrees, low / moderate O, one column per object)."""
    rows = [(f"{method} (paper, YCB-Video)", {c: f"{lo:g} / {mo:g}" for c, (lo, mo) in v.items()})
            for method, v in PAPER_TABLE1.items()]
    rows += [row for metrics in reports for row in report_rows(metrics)]
    lines = ["| method | " + " | ".join(OBJECTS) + " |", "|---|" + "---|" * len(OBJECTS)]
    lines += [f"| {label} | " + " | ".join(cells.get(c, "") for c in OBJECTS) + " |"
              for label, cells in rows]
    return "\n".join(lines)


def add_row(table: Path, report: str, checkpoint: str, method: str, test: str,
            train_data: str, command: str, training: str = CLEAN) -> Table1Row:
    """Add (or replace) the row of ``report`` (an eval-run --out folder) in ``table``."""
    from learn.checkpoint import CheckpointError, load_checkpoint  # torch only for this

    metrics = read_metrics(Path(report) / "metrics.json", f"--report {report}")
    manifest = Path(train_data) / "manifest.json"
    try:
        frames = json.loads(manifest.read_text())["frames"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise Table1Error(f"--train-data {train_data}: expected a sim-generate dataset "
                          f"with manifest.json ({exc.__class__.__name__})") from None
    try:
        trained = load_checkpoint(checkpoint)
    except CheckpointError as exc:
        raise Table1Error(str(exc)) from None  # it names --checkpoint
    row = row_from_report(metrics, method, trained, frames, test, command, training)
    write_table(table, upsert(read_table(table), row))
    return row


def build_parser() -> argparse.ArgumentParser:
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
    add.add_argument("--training", default=CLEAN, choices=TRAINING, metavar="TRAINING",
                     help="the training data's object model and depth: "
                          f"{'; '.join(TRAINING)} (default {CLEAN!r})")
    show = sub.add_parser("markdown", help="print the table's rows, per test, beside the "
                                           "paper's")
    show.add_argument("table")
    paper = sub.add_parser("paper", help="print eval-run reports in the paper's layout")
    paper.add_argument("metrics", nargs="+", metavar="METRICS_JSON",
                       help="eval-run's metrics.json")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command_name == "add":
            row = add_row(Path(args.table), args.report, args.checkpoint, args.method,
                          args.test, args.train_data, args.command, args.training)
            print(f"eval.table1: {row.method} {row.object} {row.test} ({row.loss}; "
                  f"{row.training}): "
                  f"{row.low:.1f} / {row.moderate:.1f} deg (n = {row.n_low} / "
                  f"{row.n_moderate}) -> {args.table}")
        elif args.command_name == "markdown":
            if not Path(args.table).is_file():
                raise Table1Error(f"{args.table}: no such table (docs/results/table1.json's "
                                  "format)")
            print(markdown(read_table(Path(args.table))))
        else:
            print(paper_layout([read_metrics(path) for path in args.metrics]))
    except Table1Error as exc:
        print(f"eval.table1: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
