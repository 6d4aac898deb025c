"""The occlusion mismatch: a model's rotation error under resting occluders
(a sim-sweep set) against natural clutter (a sim-generate test set) at the same O.

    .venv/bin/python -m studies.07_occlusion_mix.occlusion_gap \\
        --pair pn WORK/reports/occmix/pn_drill_sweep/samples.csv \\
                  WORK/reports/occmix/pn_drill_test/samples.csv \\
        --pair pn+occ WORK/reports/occmix/pn_drill_occmix_sweep/samples.csv \\
                      WORK/reports/occmix/pn_drill_occmix_test/samples.csv \\
        [--json gap.json] [--plot gap.png]

For each sweep level L above 0 (the sweep's groups, ``O=0.20`` ...), the sweep's cases whose
occluder is a resting one and the test set's cases are each taken where their O lies within
``--half-width`` of L (default 0.05), so both sides are compared at the same O, and the table
gives each side's mean and median error (degrees, plain: ``rot_err_deg``), its n, and the
difference and ratio of the means (sweep - test, sweep / test). Each file's first method is
read (eval/samples.py).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from eval.results import Score
from eval.samples import SamplesError, read_samples


@dataclass(frozen=True)
class Side:
    """The cases of one set within the window: count, mean and median error (degrees)."""

    n: int
    mean: float
    median: float


@dataclass(frozen=True)
class Gap:
    """One model at one sweep level: the sweep's resting-occluder cases and the test set's."""

    model: str
    level: float
    sweep: Side
    test: Side

    @property
    def ratio(self) -> float:
        return self.sweep.mean / self.test.mean if self.test.n and self.sweep.n else float("nan")

    @property
    def difference(self) -> float:
        return self.sweep.mean - self.test.mean if self.test.n and self.sweep.n else float("nan")


def side(scores: list[Score]) -> Side:
    e = np.array([s.rot_err_deg for s in scores], dtype=float)
    if not len(e):
        return Side(0, float("nan"), float("nan"))
    return Side(len(e), float(np.mean(e)), float(np.median(e)))


def sweep_levels(scores: list[Score]) -> list[float]:
    """The sweep's levels above 0, from its group labels ``O=L``; ValueError when it has none."""
    try:
        levels = {float(s.group.removeprefix("O=")) for s in scores if s.group.startswith("O=")}
    except ValueError as exc:
        raise ValueError(f"expected sim-sweep groups 'O=L' ({exc})") from exc
    if not any(lv > 0 for lv in levels):
        raise ValueError("expected a sim-sweep report, whose groups are 'O=L' with L above 0")
    return sorted(lv for lv in levels if lv > 0)


def gaps(model: str, sweep: list[Score], test: list[Score], half_width: float) -> list[Gap]:
    """One Gap per sweep level: resting-occluder sweep cases and test cases with |O - L| <
    ``half_width``."""
    out = []
    for level in sweep_levels(sweep):
        def near(s: Score, lv: float = level) -> bool:
            return abs(s.occlusion - lv) < half_width
        rest = [s for s in sweep if s.group == f"O={level:.2f}" and s.occluder == "resting"
                and near(s)]
        out.append(Gap(model, level, side(rest), side([s for s in test if near(s)])))
    return out


def markdown(rows: list[Gap], half_width: float) -> str:
    lines = [f"| model | O (+- {half_width:g}) | sweep, resting: mean / median (n) | "
             "test: mean / median (n) | sweep - test | sweep / test |",
             "|---|---|---|---|---|---|"]
    for g in rows:
        cell = [f"{s.mean:.2f} / {s.median:.2f} ({s.n})" if s.n else "no cases"
                for s in (g.sweep, g.test)]
        lines.append(f"| {g.model} | {g.level:.2f} | {cell[0]} | {cell[1]} | "
                     f"{g.difference:+.2f} | {g.ratio:.2f} |")
    return "\n".join(lines)


def plot(rows: list[Gap], path: Path) -> None:
    """Mean error against the level, the sweep's (solid) and the test set's (dashed), a colour
    per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for i, model in enumerate(dict.fromkeys(g.model for g in rows)):
        mine = [g for g in rows if g.model == model]
        levels = [g.level for g in mine]
        ax.plot(levels, [g.sweep.mean for g in mine], "o-", color=f"C{i}",
                label=f"{model}: sweep, resting occluders")
        ax.plot(levels, [g.test.mean for g in mine], "s--", color=f"C{i}",
                label=f"{model}: test set, natural clutter")
    ax.set_xlabel("occlusion O (cases within the window of each level)")
    ax.set_ylabel("mean rotation error (deg)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pair", nargs=3, action="append", required=True,
                   metavar=("NAME", "SWEEP_CSV", "TEST_CSV"),
                   help="a model's samples.csv on the sweep and on the test set (repeat)")
    p.add_argument("--half-width", type=float, default=0.05,
                   help="cases within this of the level are taken (default 0.05)")
    p.add_argument("--json", type=Path, help="also write the rows here")
    p.add_argument("--plot", type=Path, help="also draw the means against O here (PNG)")
    args = p.parse_args(argv)
    if not 0 < args.half_width <= 0.5:
        print(f"occlusion_gap: --half-width {args.half_width}: expected a number in (0, 0.5]",
              file=sys.stderr)
        return 2
    rows = []
    for name, sweep_csv, test_csv in args.pair:
        try:
            sweep = read_samples(Path(sweep_csv))
            rows += gaps(name, sweep, read_samples(Path(test_csv)), args.half_width)
        except SamplesError as exc:
            print(f"occlusion_gap: {exc}", file=sys.stderr)
            return 2
        except ValueError as exc:
            print(f"occlusion_gap: {sweep_csv}: {exc}", file=sys.stderr)
            return 2
    print(markdown(rows, args.half_width))
    if args.json:
        doc = [asdict(g) | {"difference": g.difference, "ratio": g.ratio} for g in rows]
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    if args.plot:
        plot(rows, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
