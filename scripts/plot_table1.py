"""docs/results/table1.json as a figure: per row, our low and moderate mean errors (the error
each row is judged on: eval/table1.py's ``judged``) beside the paper's +gt figures for its
object and method, on a log scale; one panel per test ("synthetic", "real-scan").

    .venv/bin/python scripts/plot_table1.py docs/results/table1.json --out docs/img/table1.png
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from eval.table1 import CLEAN, TESTS, Table1Error, Table1Row, judged, paper_cell, read_table


@dataclass(frozen=True)
class PlottedRow:
    """One row's bars (degrees): ours at low / moderate O and the paper's (NaN: none)."""

    label: str
    low: float
    moderate: float
    paper_low: float
    paper_moderate: float


def plotted_rows(rows: list[Table1Row], test: str) -> list[PlottedRow]:
    """The rows of one ``test`` in table order, labelled object, method, (for the symmetric
    loss) "sym" and a training other than the built-in's clean depth."""
    out = []
    for r in rows:
        if r.test != test:
            continue
        low, moderate = judged(r)
        paper = paper_cell(r) or (math.nan, math.nan)
        label = (f"{r.object}\n{r.method.upper()}" + (" sym" if r.loss == "symmetric" else "")
                 + ("" if r.training == CLEAN else "\n" + r.training.replace(", ", "\n")))
        out.append(PlottedRow(label, low, moderate, *map(float, paper)))
    return out


def plot(rows: list[Table1Row], path: Path) -> dict[str, list[PlottedRow]]:
    """Draw the figure into ``path`` (PNG); returns what each panel shows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    panels = {t: plotted_rows(rows, t) for t in TESTS}
    panels = {t: p for t, p in panels.items() if p}
    fig, axes = plt.subplots(1, len(panels), figsize=(4 + 1.1 * max(map(len, panels.values())),
                                                      4.6), squeeze=False, sharey=True)
    for ax, (test, shown) in zip(axes[0], panels.items()):
        x = np.arange(len(shown))
        for dx, name, colour, ours, theirs in (
                (-0.2, "low O (< 0.2)", "C0", [p.low for p in shown],
                 [p.paper_low for p in shown]),
                (0.2, "moderate O (>= 0.2)", "C1", [p.moderate for p in shown],
                 [p.paper_moderate for p in shown])):
            ax.bar(x + dx, ours, width=0.38, color=colour, label=f"ours, {name}")
            ax.scatter(x + dx, theirs, marker="_", s=300, color="black", zorder=3,
                       label="paper +gt (YCB-Video)" if dx > 0 else None)
        ax.axhline(126.5, color="grey", lw=1, ls="--", label="random rotations")
        ax.set_xticks(x, [p.label for p in shown], fontsize=8)
        ax.set_yscale("log")
        ax.set_title(f"{test} test")
        ax.grid(axis="y", alpha=0.3, which="both")
    axes[0][0].set_ylabel("mean rotation error (degrees)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return panels


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("table", type=Path, help="docs/results/table1.json")
    p.add_argument("--out", type=Path, required=True, help="the PNG to write")
    args = p.parse_args(argv)
    try:
        if not args.table.is_file():
            raise Table1Error(f"{args.table}: no such table")
        if not args.out.parent.is_dir():
            raise Table1Error(f"--out {args.out}: its folder does not exist")
        rows = read_table(args.table)
        if not rows:
            raise Table1Error(f"{args.table}: no rows")
    except Table1Error as exc:
        print(f"plot_table1: {exc}", file=sys.stderr)
        return 2
    panels = plot(rows, args.out)
    print(f"plot_table1: {sum(map(len, panels.values()))} rows -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
