"""eval-run's outputs: report.md (Table-1 style), metrics.json, samples.csv,
accuracy_curve.png (Figure-3 style), error_vs_occlusion.png and Figure-4 style overlays."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.binning import FINE_BINS, PAPER_BINS, bin_errors, describe  # noqa: E402
from eval.metrics import ADD_MAX, accuracy_curve, area_under_accuracy  # noqa: E402
from eval.overlay import overlay_figure  # noqa: E402
from eval.sources import TestSet  # noqa: E402

THRESHOLDS = np.arange(0, 181)  # degrees
CSV_FIELDS = ["method", "frame_id", "group", "object", "occlusion", "rot_err_deg",
              "rot_err_sym_deg", "add_m", "adds_m", "t_err_m"]


def by_method(records: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in records:
        out.setdefault(r["method"], []).append(r)
    return out


def column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows], float)


def summarise(rows: list[dict], error_key: str) -> dict:
    err, occ = column(rows, error_key), column(rows, "occlusion")
    groups = sorted({r["group"] for r in rows if r["group"]})
    return {
        "all": asdict(describe(err)),
        "paper_bins": [asdict(b) for b in bin_errors(err, occ, PAPER_BINS)],
        "fine_bins": [asdict(b) for b in bin_errors(err, occ, FINE_BINS)],
        "groups": {g: asdict(describe(err[[r["group"] == g for r in rows]], g))
                   for g in groups},
        "auc_rotation_180": area_under_accuracy(err, 180.0),
        "auc_add": area_under_accuracy(column(rows, "add_m"), ADD_MAX),
        "auc_adds": area_under_accuracy(column(rows, "adds_m"), ADD_MAX),
    }


def _cell(d: dict) -> str:
    if d["n"] == 0:
        return "- (0)"
    ci = "" if math.isnan(d["ci95"]) else f" ± {d['ci95']:.1f}"
    return f"{d['mean']:.1f}{ci} ({d['n']})"


def markdown(metrics: dict, error_key: str) -> list[str]:
    title = "symmetry-aware rotation error" if error_key == "rot_err_sym_deg" else \
        "rotation error"
    lines = [f"### {title} (degrees)", "",
             "| method | low (O < 0.2) | moderate (O ≥ 0.2) | all | median | AUC 0-180° | "
             "ADD AUC | ADD-S AUC |", "|---|---|---|---|---|---|---|---|"]
    for method, m in metrics.items():
        s = m[error_key]
        low, moderate = s["paper_bins"]
        lines.append(f"| {method} | {_cell(low)} | {_cell(moderate)} | {_cell(s['all'])} | "
                     f"{s['all']['median']:.1f} | {s['auc_rotation_180']:.3f} | "
                     f"{s['auc_add']:.3f} | {s['auc_adds']:.3f} |")
    lines += ["", "By occlusion factor, bins of 0.1:", "",
              "| method | " + " | ".join(label for label, _, _ in FINE_BINS) + " |",
              "|---|" + "---|" * len(FINE_BINS)]
    for method, m in metrics.items():
        lines.append(f"| {method} | " + " | ".join(_cell(b) for b in m[error_key]["fine_bins"])
                     + " |")
    groups = sorted({g for m in metrics.values() for g in m[error_key]["groups"]})
    if groups:
        lines += ["", "By sweep level (target occlusion):", "",
                  "| method | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
        for method, m in metrics.items():
            lines.append(f"| {method} | " + " | ".join(
                _cell(m[error_key]["groups"].get(g, {"n": 0})) for g in groups) + " |")
    return lines + [""]


def write_report(out: Path, test: TestSet, records: list[dict]) -> dict:
    """Write every output into ``out``; returns the metrics dict."""
    out.mkdir(parents=True, exist_ok=True)
    methods = by_method(records)
    symmetric = test.identity.symmetry["kind"] != "none"
    keys = ["rot_err_deg"] + (["rot_err_sym_deg"] if symmetric else [])
    metrics = {m: {k: summarise(rows, k) for k in keys} for m, rows in methods.items()}
    skipped = {k: v for k, v in test.skipped.items() if v}
    lines = [f"# Rotation error by occlusion: {test.identity.name}", "",
             f"Test data: {test.description}; {len(test.cases)} target instances"
             + (f"; skipped: {', '.join(f'{v} {k}' for k, v in skipped.items())}" if skipped
                else "; none skipped") + ".",
             f"Object frame: {test.identity.asset_source} (symmetry: "
             f"{test.identity.symmetry['kind']}).", "",
             "Cells are mean ± half width of the 95% confidence interval (Student's t on the "
             "mean) and, in brackets, n; an empty bin shows `- (0)`. AUC 0-180°: area under "
             "the accuracy-vs-threshold curve of the rotation error; ADD / ADD-S AUC: up to "
             "10 cm, as the YCB-Video toolbox computes them (the translation is the case's "
             "estimate, so with gt translation they score the rotation alone). For scale: "
             "uniformly random rotations give a mean error of 126.5° (AUC 0-180° 0.30).", ""]
    for key in keys:
        lines += markdown(metrics, key)
    lines += ["![accuracy curve](accuracy_curve.png)", "",
              "![error vs occlusion](error_vs_occlusion.png)", ""]
    for i, (method, rows) in enumerate(methods.items()):
        name = f"overlays_{i}.png"
        overlay_figure(method, rows, test, out / name)
        lines += [f"Overlays, {method} (best, median and worst case per occlusion bin):", "",
                  f"![overlays {method}]({name})", ""]
    (out / "report.md").write_text("\n".join(lines))
    (out / "metrics.json").write_text(json.dumps(
        {"object": test.identity.to_dict(), "test_data": test.description,
         "cases": len(test.cases), "skipped": test.skipped, "methods": metrics}, indent=1))
    with open(out / "samples.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        w.writerows(records)
    key = keys[-1]
    plot_accuracy(methods, key, out / "accuracy_curve.png")
    plot_error_vs_occlusion(metrics, key, out / "error_vs_occlusion.png")
    return metrics


def plot_accuracy(methods: dict[str, list[dict]], key: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for method, rows in methods.items():
        err = column(rows, key)
        ax.plot(THRESHOLDS, accuracy_curve(err, THRESHOLDS),
                label=f"{method} (AUC {area_under_accuracy(err, 180.0):.3f})")
    t = np.radians(THRESHOLDS)
    ax.plot(THRESHOLDS, (t - np.sin(t)) / np.pi, "--", color="grey", lw=1,
            label="random rotations")  # the angle's CDF for uniformly random rotations
    ax.set(xlabel="rotation error threshold (degrees)", ylabel="fraction of predictions below",
           xlim=(0, 180), ylim=(0, 1.01), title="accuracy vs threshold")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_error_vs_occlusion(metrics: dict, key: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for method, m in metrics.items():
        bins = [b for b in m[key]["fine_bins"] if b["n"] > 0]
        x = np.array([(b["lo"] + b["hi"]) / 2 for b in bins])
        mean = np.array([b["mean"] for b in bins])
        ci = np.nan_to_num(np.array([b["ci95"] for b in bins]))
        ax.plot(x, mean, "o-", label=method)
        ax.fill_between(x, mean - ci, mean + ci, alpha=0.2)
    ax.axvline(0.2, color="k", ls="--", lw=1)
    ax.set(xlabel="occlusion factor O (bins of 0.1)", ylabel="mean rotation error (degrees)",
           xlim=(0, 1), title="error vs occlusion (band: 95% CI)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
