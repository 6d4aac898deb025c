"""eval-run's outputs, written from an EvalResult (eval/results.py): report.md (Table-1
style, eval/markdown.py), metrics.json, samples.csv, accuracy_curve.png (Figure-3 style),
error_vs_occlusion.png and Figure-4 style overlays."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.bop_summary import BOPSummary  # noqa: E402
from eval.markdown import report_markdown  # noqa: E402
from eval.metrics import accuracy_curve, vocap_auc  # noqa: E402
from eval.overlay import overlay_figure  # noqa: E402
from eval.results import EvalResult, Score, evaluation_result  # noqa: E402
from eval.samples import write_samples  # noqa: E402
from eval.testsets import TestSet  # noqa: E402

THRESHOLDS = np.arange(0, 181)  # degrees
#: one colour per kind of method in every plot, whatever the order the methods come in: a
#: method named after a PN or DG run folder (``pn``, ``pn80k``, ``dg_drill``), PoseCNN's rows
FIXED_COLOURS = {"pn": "C0", "dg": "C1", "PoseCNN": "C2", "PoseCNN+ICP": "C3"}


def method_colours(methods: list[str]) -> dict[str, str]:
    """Method -> matplotlib colour: the first method of each kind in FIXED_COLOURS (a PN or DG
    run by its first two letters) gets that kind's colour; the other methods, a second PN run
    included, the next colours in order (C4, C5, ...)."""
    colours, spare, taken = {}, (f"C{i}" for i in range(4, 10_000)), set()
    for m in methods:
        fixed = FIXED_COLOURS.get(m if m in FIXED_COLOURS else m[:2].lower())
        colours[m] = fixed if fixed is not None and fixed not in taken else next(spare)
        taken.add(colours[m])
    return colours


def write_report(out: Path, test: TestSet, scores: list[Score],
                 bop: dict[str, BOPSummary] | None = None) -> dict:
    """Compute the result of ``scores`` (and the methods' BOP scores ``bop``, when given) on
    ``test`` and write every output into ``out``; returns metrics.json's per-method summaries
    (method -> error kind, and ``bop`` -> statistics)."""
    result = evaluation_result(test.identity.to_dict(), test.description,
                               [c.occlusion for c in test.cases], test.skipped, scores, bop)
    out.mkdir(parents=True, exist_ok=True)
    overlays = {}
    for i, m in enumerate(result.methods):
        overlays[m.method] = f"overlays_{i}.png"
        overlay_figure(m.method, result.scores_of(m.method), test, out / overlays[m.method])
    (out / "report.md").write_text(report_markdown(
        result, [(c.group, c.occluder) for c in test.cases], overlays))
    metrics = result.to_json()
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    write_samples(out / "samples.csv", scores)
    key = result.error_keys[-1]
    plot_accuracy(result, key, out / "accuracy_curve.png")
    plot_error_vs_occlusion(result, key, out / "error_vs_occlusion.png")
    return metrics["methods"]


def plot_accuracy(result: EvalResult, key: str, path: Path) -> None:
    """Figure-3 style: the fraction of each method's errors ``key`` below each threshold."""
    fig, ax = plt.subplots(figsize=(5.5, 4))
    colours = method_colours([m.method for m in result.methods])
    for m in result.methods:
        err = np.array([s.error(key) for s in result.scores_of(m.method)], float)
        ax.plot(THRESHOLDS, accuracy_curve(err, THRESHOLDS), color=colours[m.method],
                label=f"{m.method} (VOCap AUC {vocap_auc(err, 180.0):.3f})")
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


def plot_error_vs_occlusion(result: EvalResult, key: str, path: Path) -> None:
    """Each method's mean error ``key`` per bin of 0.1 with its 95% interval."""
    fig, ax = plt.subplots(figsize=(5.5, 4))
    colours = method_colours([m.method for m in result.methods])
    for m in result.methods:
        bins = [b for b in m.errors[key].bins.fine_bins if b.n > b.no_output]
        x = np.array([(b.lo + b.hi) / 2 for b in bins])
        mean = np.array([b.mean for b in bins])
        ci = np.nan_to_num(np.array([b.ci95 for b in bins]))
        ax.plot(x, mean, "o-", color=colours[m.method], label=m.method)
        # an error lies in [0, 180] degrees, and so does its mean: the band is cut there
        ax.fill_between(x, np.clip(mean - ci, 0, 180), np.clip(mean + ci, 0, 180),
                        color=colours[m.method], alpha=0.2)
    ax.axvline(0.2, color="k", ls="--", lw=1)
    ax.set(xlabel="occlusion factor O (bins of 0.1)", ylabel="mean rotation error (degrees)",
           xlim=(0, 1), title="error vs occlusion (band: 95% CI)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
