"""What the studies share: a training run of a variant, its score on a held-out test set by
the paper's occlusion bins, the cells of a study's table, and the link from a study's README
to its figure (eval/markdown.py's ``replace_section`` rewrites the README's marked section)."""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eval.binning import PAPER_BINS, bin_errors, in_bin
from eval.evaluate import evaluate
from eval.testsets import synthetic_test_set
from learn.config import TrainConfig
from learn.train import Run


@dataclass(frozen=True)
class Variant:
    """One training run of the comparison: a recipe and the settings it overrides."""

    name: str
    arch: str
    recipe: str
    overrides: dict = field(default_factory=dict)
    epochs_factor: float = 1.0  # DG: fewer epochs (it is ~8x slower per sample)

    def flags(self) -> str:
        extra = " ".join(f"--{k.replace('_', '-')} {v}" for k, v in self.overrides.items())
        return f"--arch {self.arch} --recipe {self.recipe} {extra}".strip()


def score(checkpoint: Path, test_dir: Path) -> dict:
    """Held-out test errors (degrees) of a checkpoint: per paper bin n, mean, median, and
    accuracy at 10/20/30 degrees."""
    test = synthetic_test_set(test_dir, "drill")
    scores = evaluate([checkpoint], test)
    err = np.array([s.rot_err_deg for s in scores])
    occ = np.array([s.occlusion for s in scores])
    out = {}
    for stats, (label, lo, hi) in zip(bin_errors(err, occ, PAPER_BINS), PAPER_BINS):
        sel = err[in_bin(occ, lo, hi)]
        out[label] = {"n": stats.n, "mean": stats.mean, "median": stats.median,
                      **{f"acc{t}": float((sel < t).mean()) if len(sel) else math.nan
                         for t in (10, 20, 30)}}
    return out


def train(variant: Variant, train_dir: Path, run_dir: Path, epochs: int, size: dict) -> dict:
    config = TrainConfig.for_recipe(
        variant.recipe, object="drill", out=str(run_dir), data=str(train_dir), arch=variant.arch,
        epochs=max(1, round(epochs * variant.epochs_factor)), workers=0,
        resume=(run_dir / "last.pt").exists(), **{**variant.overrides, **size})
    start = time.perf_counter()
    history = Run.create(config).fit()
    return {"config": config.to_dict(), "history": history,
            "seconds": time.perf_counter() - start}


RUN_COLUMNS = ("wall-clock (min) | val (deg) | low O mean / median | low O acc@10/20/30 | "
               "moderate O mean / median | moderate O acc@10/20/30")  # run_cells' headers


def run_cells(r: dict) -> str:
    """The table cells every study row ends with: wall-clock, val, then the held-out test
    errors at low and moderate O (mean / median, accuracy at 10/20/30 degrees)."""
    lo, mo = r["test"]["low"], r["test"]["moderate"]
    return (f"{r['seconds'] / 60:.1f} | {r['history'][-1]['val_error_deg']:.1f} | "
            f"{lo['mean']:.1f} / {lo['median']:.1f} | "
            f"{lo['acc10']:.2f} / {lo['acc20']:.2f} / {lo['acc30']:.2f} | "
            f"{mo['mean']:.1f} / {mo['median']:.1f} | "
            f"{mo['acc10']:.2f} / {mo['acc20']:.2f} / {mo['acc30']:.2f}")


def test_set_note(results: list[dict]) -> str:
    n_lo, n_mo = results[0]["test"]["low"]["n"], results[0]["test"]["moderate"]["n"]
    return (f"Held-out test set: {n_lo} segments at low O (< 0.2), {n_mo} at moderate O "
            "(>= 0.2). Errors in degrees; accuracy = fraction below 10/20/30 degrees; val = "
            "the last epoch's mean error on the held-out shards of the training set.")


def relative_to_doc(path: Path, doc: Path) -> str:
    """``path`` as the Markdown file ``doc`` links it: relative to doc's folder (a study's
    README links docs/img as ../../docs/img)."""
    return os.path.relpath(path.resolve(), doc.resolve().parent)
