"""Figure-4 style overlays: the model drawn at the predicted and at the true pose over the
image, for the best, median and worst case of each occlusion bin."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from eval.binning import FINE_BINS, in_bin  # noqa: E402
from eval.results import Score  # noqa: E402
from eval.testsets import TestSet  # noqa: E402
from sim.core.geometry import transform_points  # noqa: E402


def project(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(P, 3) camera-frame points -> (P, 2) pixel coordinates (OpenCV convention)."""
    uv = points @ K.T
    return uv[:, :2] / uv[:, 2:3]


def pick_cases(scores: list[Score]) -> list[tuple[str, str, Score]]:
    """(bin label, best|median|worst, score) for every fine bin with a pose to draw (misses
    have none)."""
    scores = [s for s in scores if s.output]
    picks = []
    occ = np.array([s.occlusion for s in scores])
    for label, lo, hi in FINE_BINS:
        rows = [scores[i] for i in np.flatnonzero(in_bin(occ, lo, hi))]
        if not rows:
            continue
        rows.sort(key=lambda s: s.rot_err_sym_deg)
        for kind, r in zip(("best", "median", "worst"), (rows[0], rows[len(rows) // 2],
                                                         rows[-1])):
            picks.append((label, kind, r))
    return picks


def overlay_figure(method: str, scores: list[Score], test: TestSet, path: Path) -> None:
    """One row per non-empty fine bin, columns best / median / worst: green = true pose,
    red = predicted rotation at the estimated translation; crops around the object."""
    picks = pick_cases(scores)
    if not picks:
        return
    by_frame = {c.frame_id + c.group: c for c in test.cases}
    rows = len(picks) // 3
    fig, axes = plt.subplots(rows, 3, figsize=(7.5, 2.6 * rows), squeeze=False)
    points = test.model_points[:: max(1, len(test.model_points) // 400)]
    for ax, (label, kind, r) in zip(axes.ravel(), picks):
        case = by_frame[r.frame_id + r.group]
        image, K = test.image_of(case)
        T_pred = np.eye(4)
        T_pred[:3, :3], T_pred[:3, 3] = np.asarray(r.R_pred), np.asarray(r.t_pred)
        true_uv = project(transform_points(points, case.pose), K)
        pred_uv = project(transform_points(points, T_pred), K)
        ax.imshow(image)
        ax.scatter(*true_uv.T, s=1.5, c="lime", label="true")
        ax.scatter(*pred_uv.T, s=1.5, c="red", label="predicted")
        lo, hi = true_uv.min(0) - 40, true_uv.max(0) + 40
        ax.set_xlim(max(lo[0], 0), min(hi[0], image.shape[1]))
        ax.set_ylim(min(hi[1], image.shape[0]), max(lo[1], 0))
        ax.set_title(f"O {label} {kind}: {r.rot_err_sym_deg:.1f}° (O={r.occlusion:.2f})",
                     fontsize=7)
        ax.axis("off")
    axes[0, 0].legend(loc="lower left", fontsize=6, markerscale=4)
    fig.suptitle(f"{method}: green = true pose, red = predicted", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
