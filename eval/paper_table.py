"""Our results in the layout of the paper's Table 1, next to its numbers.

Table 1 of Gao et al. (docs/design.md, "Table 1 of the paper"): mean rotation error in degrees
on the YCB-Video keyframes, low (O < 0.2) / moderate (O >= 0.2) occlusion, per object. Each
``metrics.json`` that ``eval-run`` wrote adds one row per method it scored, labelled with the
test data, in the column of its object; the paper's rows come first.

    python -m eval.paper_table REPORT/metrics.json [REPORT/metrics.json ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

OBJECTS = {"banana": "011_banana", "drill": "035_power_drill", "clamp": "052_extra_large_clamp"}
PAPER_TABLE1 = {  # method -> column -> (low, moderate), degrees, YCB-Video keyframes
    "PN+gt": {"banana": (9.9, 5.7), "drill": (6.5, 13.0), "clamp": (11.2, 5.7)},
    "DG+gt": {"banana": (7.1, 9.8), "drill": (4.3, 2.6), "clamp": (34.1, 68.2)},
    "PoseCNN+ICP": {"banana": (56.5, 7.1), "drill": (6.9, 44.1), "clamp": (115.5, 140.5)},
}


def our_rows(metrics: dict) -> list[tuple[str, dict[str, str]]]:
    """(row label, {column: "low / moderate"}) for every method of one eval-run report."""
    column = next((c for c, name in OBJECTS.items() if name == metrics["object"]["name"]), None)
    if column is None:
        raise ValueError(f"object {metrics['object']['name']!r} is not in Table 1 "
                         f"(expected one of {', '.join(OBJECTS.values())})")
    rows = []
    for method, m in metrics["methods"].items():
        low, moderate = (PaperCell.of(m["rot_err_deg"]["paper_bins"], label)
                         for label in ("low", "moderate"))
        rows.append((f"{method.upper()} (ours; {metrics['test_data']}; "
                     f"n = {low.n} / {moderate.n})", {column: f"{low} / {moderate}"}))
    return rows


@dataclass(frozen=True)
class PaperCell:
    """One of Table 1's numbers: the mean error (degrees) of a paper bin and its n."""

    n: int
    mean: float

    @classmethod
    def of(cls, paper_bins: list[dict], label: str) -> PaperCell:
        """The bin ``label`` of metrics.json's ``paper_bins`` (by label, not position; only n
        and mean are read, so reports of any version do)."""
        b = next((b for b in paper_bins if b["label"] == label), None)
        if b is None:
            raise KeyError(f"paper bin {label!r} missing from metrics.json")
        return cls(int(b["n"]), float(b["mean"]))

    def __str__(self) -> str:
        return "-" if self.n == 0 else f"{self.mean:.1f}"


def markdown(reports: list[dict]) -> str:
    """Table 1's rows, then ours, as one Markdown table (mean degrees, low / moderate O)."""
    rows = [(f"{method} (paper, YCB-Video)", {c: f"{lo:g} / {mo:g}" for c, (lo, mo) in v.items()})
            for method, v in PAPER_TABLE1.items()]
    rows += [row for metrics in reports for row in our_rows(metrics)]
    lines = ["| method | " + " | ".join(OBJECTS) + " |", "|---|" + "---|" * len(OBJECTS)]
    lines += [f"| {label} | " + " | ".join(cells.get(c, "") for c in OBJECTS) + " |"
              for label, cells in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m eval.paper_table", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("metrics", nargs="+", metavar="METRICS_JSON", help="eval-run's metrics.json")
    args = p.parse_args(argv)
    reports = []
    for path in args.metrics:
        try:
            reports.append(json.loads(Path(path).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            print(f"eval.paper_table: {path}: expected eval-run's metrics.json ({exc})",
                  file=sys.stderr)
            return 2
    try:
        print(markdown(reports))
    except (KeyError, TypeError, ValueError) as exc:
        print(f"eval.paper_table: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
