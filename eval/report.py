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

from eval.binning import FINE_BINS, PAPER_BINS, bin_errors, clip_occlusion, describe  # noqa: E402
from eval.metrics import ADD_MAX, accuracy_curve, vocap_auc  # noqa: E402
from eval.overlay import overlay_figure  # noqa: E402
from eval.sources import TestSet  # noqa: E402
from sim.sweep import OCCLUDERS  # noqa: E402

THRESHOLDS = np.arange(0, 181)  # degrees
CSV_FIELDS = ["method", "frame_id", "group", "occluder", "object", "occlusion", "output",
              "rot_err_deg", "rot_err_sym_deg", "add_m", "adds_m", "t_err_m"]


def by_method(records: list[dict]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in records:
        out.setdefault(r["method"], []).append(r)
    return out


def column(rows: list[dict], key: str) -> np.ndarray:
    return np.array([r[key] for r in rows], float)


def summarise(rows: list[dict], error_key: str) -> dict:
    """Statistics of one method's errors (misses are ``inf``): overall, per paper and fine
    bin of clipped O, per sweep level, the same split by occluder, and the VOCap AUCs."""
    out = binned(rows, error_key)
    out["all"] = asdict(describe(column(rows, error_key)))
    out["paper_bins"] = [asdict(b) for b in bin_errors(column(rows, error_key),
                                                        column(rows, "occlusion"), PAPER_BINS)]
    out["occluders"] = {m: binned([r for r in rows if r["occluder"] == m], error_key)
                        for m in OCCLUDERS if any(r["occluder"] == m for r in rows)}
    out["vocap_auc_rotation_180"] = vocap_auc(column(rows, error_key), 180.0)
    out["vocap_auc_add"] = vocap_auc(column(rows, "add_m"), ADD_MAX)
    out["vocap_auc_adds"] = vocap_auc(column(rows, "adds_m"), ADD_MAX)
    return out


def binned(rows: list[dict], error_key: str) -> dict:
    """Fine bins of clipped O and sweep levels (``group``) of some records."""
    err, occ = column(rows, error_key), column(rows, "occlusion")
    groups = sorted({r["group"] for r in rows if r["group"]})
    return {"fine_bins": [asdict(b) for b in bin_errors(err, occ, FINE_BINS)],
            "groups": {g: asdict(describe(err[[r["group"] == g for r in rows]], g))
                       for g in groups}}


def _cell(d: dict) -> str:
    missed = f"; {d['no_output']} no output" if d["no_output"] else ""
    if d["n"] == d["no_output"]:
        return f"- ({d['n']}{missed})"
    ci = "" if math.isnan(d["ci95"]) else f" ± {d['ci95']:.1f}"
    return f"{d['mean']:.1f}{ci} ({d['n']}{missed})"


def _number(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.1f}"


def _table(header: str, labels: list[str], rows: list[tuple[str, list[dict]]]) -> list[str]:
    return ["", header, "", "| method | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels),
            *(f"| {name} | " + " | ".join(_cell(c) for c in cells) + " |" for name, cells in rows)]


def markdown(metrics: dict, error_key: str) -> list[str]:
    title = "symmetry-aware rotation error" if error_key == "rot_err_sym_deg" else \
        "rotation error"
    lines = [f"### {title} (degrees)", "",
             "| method | low (O < 0.2) | moderate (O ≥ 0.2) | all | median | no output | "
             "VOCap AUC 0-180° | ADD VOCap AUC | ADD-S VOCap AUC |",
             "|---|---|---|---|---|---|---|---|---|"]
    for method, m in metrics.items():
        s = m[error_key]
        low, moderate = s["paper_bins"]
        lines.append(f"| {method} | {_cell(low)} | {_cell(moderate)} | {_cell(s['all'])} | "
                     f"{_number(s['all']['median'])} | {s['all']['no_output']} | "
                     f"{s['vocap_auc_rotation_180']:.3f} | {s['vocap_auc_add']:.3f} | "
                     f"{s['vocap_auc_adds']:.3f} |")
    fine = [label for label, _, _ in FINE_BINS]
    lines += _table("By occlusion factor (achieved O), bins of 0.1:", fine,
                    [(method, m[error_key]["fine_bins"]) for method, m in metrics.items()])
    groups = sorted({g for m in metrics.values() for g in m[error_key]["groups"]})
    if groups:
        def cells(d: dict) -> list[dict]:
            return [d.get(g, {"n": 0, "no_output": 0}) for g in groups]

        lines += _table("By sweep level (nominal, the target occlusion asked for):", groups,
                        [(method, cells(m[error_key]["groups"])) for method, m in metrics.items()])
        split = [(f"{method} ({mode})", s) for method, m in metrics.items()
                 for mode, s in m[error_key]["occluders"].items()]
        if split:
            lines += _table("By sweep level and occluder (how each frame reached its level):",
                            groups, [(name, cells(s["groups"])) for name, s in split])
            lines += _table("By achieved O and occluder, bins of 0.1:", fine,
                            [(name, s["fine_bins"]) for name, s in split])
    return lines + [""]


def occluder_counts(test: TestSet) -> str:
    """Which frames used which occluder, per sweep level (empty when not recorded)."""
    parts = []
    for g in sorted({c.group for c in test.cases}):
        cases = [c for c in test.cases if c.group == g and c.occluder]
        counts = [f"{sum(c.occluder == m for c in cases)} {m}" for m in OCCLUDERS
                  if any(c.occluder == m for c in cases)]
        if counts:
            parts.append(f"{g or 'all'}: {', '.join(counts)}")
    return ("Occluders placed by occlusion control (target instances): " + "; ".join(parts)
            + " (per frame in samples.csv, column occluder).") if parts else ""


def write_report(out: Path, test: TestSet, records: list[dict]) -> dict:
    """Write every output into ``out``; returns the metrics dict."""
    out.mkdir(parents=True, exist_ok=True)
    methods = by_method(records)
    symmetric = test.identity.symmetry["kind"] != "none"
    keys = ["rot_err_deg"] + (["rot_err_sym_deg"] if symmetric else [])
    metrics = {m: {k: summarise(rows, k) for k in keys} for m, rows in methods.items()}
    skipped = {k: v for k, v in test.skipped.items() if v}
    clipped = clip_occlusion([c.occlusion for c in test.cases])[1]
    below = sum(c.occlusion < 0 for c in test.cases)
    lines = [f"# Rotation error by occlusion: {test.identity.name}", "",
             f"Test data: {test.description}; {len(test.cases)} target instances"
             + (f"; skipped: {', '.join(f'{v} {k}' for k, v in skipped.items())}" if skipped
                else "; none skipped") + ".",
             f"Object frame: {test.identity.asset_source} (symmetry: "
             f"{test.identity.symmetry['kind']}).",
             f"Occlusion bins use O clipped to [0, 1]: {clipped} cases clipped ({below} below "
             f"0, {clipped - below} above 1); every case is in exactly one bin of each table.",
             *([occluder_counts(test)] if occluder_counts(test) else []), "",
             "Every method is scored on every case. A method that produced no pose for a case "
             "(no segment points or translation estimate, or PoseCNN missed the object) scores "
             "it as a miss, an infinite error, as the YCB-Video toolbox does: it counts in n "
             "and in the no-output column, fails every accuracy threshold and lowers every "
             "AUC, but stays out of the mean, the interval and the median, which are over the "
             "cases with a pose. Cells are mean ± half width of the 95% confidence interval "
             "(Student's t on the mean) and, in brackets, n (and the misses among them); an "
             "empty bin shows `- (0)`. VOCap AUC: the YCB-Video toolbox's area under the "
             "accuracy-vs-threshold curve (its VOCap: sorted errors, accuracy k/n at the k-th, "
             "each step credited with the accuracy at its right end, normalised), up to 180° "
             "for the rotation error and up to 10 cm for ADD and ADD-S (the translation is the "
             "case's estimate, so with gt translation they score the rotation alone). For "
             "scale: uniformly random rotations give a mean error of 126.5° (AUC 0-180° 0.30).",
             ""]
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
         "cases": len(test.cases), "skipped": test.skipped,
         "occlusion_clipped": {"below_0": int(below), "above_1": int(clipped - below)},
         "methods": metrics}, indent=1))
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
                label=f"{method} (VOCap AUC {vocap_auc(err, 180.0):.3f})")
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
        bins = [b for b in m[key]["fine_bins"] if b["n"] > b["no_output"]]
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
