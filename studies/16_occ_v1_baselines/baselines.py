"""The baselines on a render of the benchmark rotsim-occ-v1 (this study's README.md): every
shipped model of each object and the two reference methods (principal axes, uniformly random
rotations), scored by eval-run; their rows
go into Table 1 (docs/results/table1.json, test ``rotsim-occ-v1``, named by the benchmark's
digest; its tables in docs/results.md rewritten from the file), their figures into
docs/results/benchmark.json, a table into docs/benchmark.md (between its benchmark markers)
and the curves of error against O into docs/img/benchmark_occ_v1.png.

    sim-bench rotsim-occ-v1 --out WORK/occ-v1
    .venv/bin/python -m studies.16_occ_v1_baselines.baselines --bench WORK/occ-v1 \
        [--reports reports/bench]

Reports already written are reused (delete one to redo it). The shipped models are the weights
files of Table 1's synthetic rows, except those trained on the registered scan (scored in the
scan's frame, through its registration, a separate run). A benchmark row scores the shipped
(float16) file itself, named in its command: it has no weights, sha256 or float16 fields, which
belong to the rows of a checkpoint and its file (weights/README.md compares them).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import torch

from eval.cli import main as eval_main
from eval.markdown import replace_section
from eval.table1 import OBJECTS, read_table, row_from_report, upsert, write_table
from eval.table1 import markdown as table1_markdown
from sim.bench.definition import benchmark

ROOT = Path(__file__).resolve().parents[2]
NAME = "rotsim-occ-v1"
REFERENCES = {"principal axes": "examples.principal_axes:factory",
              "random rotations": "examples.random_rotations:factory"}
COLUMNS = {**OBJECTS, "pitcher": "019_pitcher_base"}  # Table 1's column -> catalogue name


def shipped_models(table: list, column: str) -> list[tuple[str, Path, str]]:
    """(label, weights file, training) of the object's shipped models (not the scan's)."""
    seen, out = set(), []
    for row in table:
        if (row.object == column and row.weights and row.test == "synthetic"
                and "scan" not in row.training and row.weights not in seen):
            seen.add(row.weights)
            out.append((Path(row.weights).stem, ROOT / row.weights, row.training))
    return out


def report(bench_dir: Path, name: str, column: str, models: list, out: Path) -> dict:
    """eval-run's metrics.json of the models and references on the object's part folders."""
    if not (out / "metrics.json").exists():
        argv = [a for _, path, _ in models for a in ("--checkpoint", str(path))]
        argv += [a for spec in REFERENCES.values() for a in ("--model", spec)]
        argv += ["--data", str(bench_dir / name), "--object", column, "--out", str(out),
                 "--bop-scores"]
        if eval_main(argv) != 0:
            raise SystemExit(f"baselines: eval-run {' '.join(argv)} failed")
    return json.loads((out / "metrics.json").read_text())


def summary(metrics: dict, label: str) -> dict:
    """One method's figures: paper bins, all, the curve over fine bins, BOP's AR; for an object
    with a symmetry, the symmetry-aware error's too (``sym``: the least over its group)."""
    scored = metrics["methods"][label]

    def figures(err: dict) -> dict:
        bins = {b["label"]: b for b in err["paper_bins"]}
        return {"low": bins["low"]["mean"], "moderate": bins["moderate"]["mean"],
                "all": err["all"]["mean"], "median": err["all"]["median"],
                "n_low": bins["low"]["n"], "n_moderate": bins["moderate"]["n"],
                "curve": [[b["label"], b["n"], b["mean"]] for b in err["fine_bins"]]}

    out = {**figures(scored["rot_err_deg"]), "ar": scored.get("bop", {}).get("ar")}
    if scored.get("rot_err_sym_deg"):
        out["sym"] = figures(scored["rot_err_sym_deg"])
    return out


def label_of(metrics: dict, wanted: str) -> str:
    """The report's name for a method (eval-run names models after their files, references
    after their factories' modules)."""
    matches = [m for m in metrics["methods"] if wanted.replace(" ", "_") in m]
    if not matches:
        raise SystemExit(f"baselines: no method like {wanted!r} in {list(metrics['methods'])}")
    return matches[0]


def markdown(label: str, results: dict) -> str:
    lines = [f"Mean rotation error (degrees) on `{label}`, low (O < 0.2) / moderate (O >= 0.2) "
             "/ all, the symmetry-aware error's (the least over the object's symmetry group: "
             "the clamp's half turn) where the object has one, and BOP's average recall AR "
             "(VSD, MSSD, MSPD):", "",
             "| object | method | low | moderate | all | symmetry-aware: low / moderate / all "
             "| AR |", "|---|---|---|---|---|---|---|"]
    for column, methods in results.items():
        for method, s in methods.items():
            ar = "-" if s["ar"] is None else f"{s['ar']:.3f}"
            sym = s.get("sym")
            aware = "-" if sym is None else f"{sym['low']:.1f} / {sym['moderate']:.1f} / " \
                                            f"{sym['all']:.1f}"
            lines.append(f"| {column} | {method} | {s['low']:.1f} | {s['moderate']:.1f} | "
                         f"{s['all']:.1f} | {aware} | {ar} |")
    return "\n".join(lines)


#: the reference methods' lines: the same in every panel
REFERENCE_STYLE = {"principal axes": {"color": "black", "linestyle": "--"},
                   "random rotations": {"color": "grey", "linestyle": ":"}}


def plot(results: dict, label: str, path: Path) -> None:
    """One panel per object: mean error (the symmetry-aware one where the object has a
    symmetry) per bin of O, a line per method, each panel with its own legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(4.2 * len(results), 3.6), sharey=True)
    for ax, (column, methods) in zip(axes, results.items()):
        aware = all("sym" in s for s in methods.values())
        models = [m for m in methods if m not in REFERENCE_STYLE]
        for method, s in methods.items():
            curve = s["sym"]["curve"] if aware else s["curve"]
            mid = [float(lb.split("-")[0]) + 0.05 for lb, n, _ in curve if n]
            mean = [m for _, n, m in curve if n]
            style = (REFERENCE_STYLE[method] if method in REFERENCE_STYLE
                     else {"color": f"C{models.index(method)}"})
            ax.plot(mid, mean, marker="o", ms=3, label=method, **style)
        ax.set_title(f"{column} (symmetry-aware error)" if aware else column)
        ax.set_xlabel("occlusion factor O (bins of 0.1)")
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("mean rotation error (deg)")
    fig.suptitle(f"{label}: mean rotation error against O, per object")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", type=Path, required=True, help="a sim-bench --out folder")
    p.add_argument("--reports", type=Path, default=Path("reports/bench"))
    p.add_argument("--table", type=Path, default=ROOT / "docs/results/table1.json")
    p.add_argument("--json", type=Path, default=ROOT / "docs/results/benchmark.json")
    p.add_argument("--doc", type=Path, default=ROOT / "docs/benchmark.md")
    p.add_argument("--results-doc", type=Path, default=ROOT / "docs/results.md")
    p.add_argument("--figure", type=Path, default=ROOT / "docs/img/benchmark_occ_v1.png")
    args = p.parse_args()
    bench = benchmark(NAME)
    label = bench.label()
    for part in bench.parts:
        index = args.bench / part.object / "bench.json"
        if not index.exists() or json.loads(index.read_text())["digest"] != bench.digest():
            raise SystemExit(f"baselines: {args.bench} is not a render of {label} (render it "
                             f"with sim-bench {NAME} --out {args.bench})")
    table = read_table(args.table)
    results: dict[str, dict] = {}
    for column, name in COLUMNS.items():
        models = shipped_models(table, column)
        metrics = report(args.bench, name, column, models, args.reports / column)
        results[column] = {}
        for stem, path, training in models:
            method = label_of(metrics, stem)
            results[column][stem] = summary(metrics, method)
            payload = torch.load(path, map_location="cpu", weights_only=False)
            command = (f"sim-bench {NAME} --out DIR --only {column} && eval-run --checkpoint "
                       f"{path.relative_to(ROOT)} --data DIR/{name} --object {column}")
            row = row_from_report(metrics, method, payload,
                                  payload["training_data"]["frames"], NAME, command, training)
            table = upsert(table, replace(row, test_digest=label))
        for ref, spec in REFERENCES.items():
            results[column][ref] = summary(metrics, label_of(metrics, spec.split(":")[0]
                                                              .split(".")[-1]))
    write_table(args.table, table)
    replace_section(args.results_doc, table1_markdown(read_table(args.table)),
                    "<!-- table1:begin -->",
                    "<!-- table1:end -->")
    args.json.write_text(json.dumps({"benchmark": label, "results": results}, indent=1) + "\n")
    replace_section(args.doc, markdown(label, results), "<!-- benchmark:begin -->",
                    "<!-- benchmark:end -->")
    plot(results, label, args.figure)
    print(markdown(label, results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
