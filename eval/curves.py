"""Learning curves of training runs: validation error and training loss (degrees) against the
training samples seen, one line per run, in the colours of eval-run's plots (PN and DG)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eval.report import method_colours


@dataclass(frozen=True)
class LearningCurve:
    """One run's curve: per epoch (E,) the training samples seen so far, the validation error
    and the training loss (degrees)."""

    name: str
    samples_seen: np.ndarray
    val_error_deg: np.ndarray
    train_loss_deg: np.ndarray


def learning_curve(name: str, history: list[dict]) -> LearningCurve:
    """The curve of a run's history: per-epoch dicts with samples (that epoch's),
    val_error_deg and train_loss_deg, as learn-train's metrics.csv and checkpoints hold."""
    return LearningCurve(name, np.cumsum([h["samples"] for h in history]),
                         np.array([h["val_error_deg"] for h in history], float),
                         np.array([h["train_loss_deg"] for h in history], float))


def plot_learning_curves(runs: list[tuple[str, list[dict]]], path: Path) -> None:
    """Two panels, validation error and training loss (degrees), against samples seen, one
    line per (name, history); history: per-epoch dicts with samples, val_error_deg and
    train_loss_deg."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    colours = method_colours([name for name, _ in runs])
    for name, history in runs:
        curve = learning_curve(name, history)
        for ax, values in zip(axes, (curve.val_error_deg, curve.train_loss_deg)):
            ax.plot(curve.samples_seen, values, marker=".", label=name, color=colours[name])
    for ax, title in zip(axes, ("validation error (held-out shards)", "training loss")):
        ax.set_xlabel("training samples seen")
        ax.set_ylabel("mean rotation error (deg)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
