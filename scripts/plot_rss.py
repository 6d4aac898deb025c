"""Plot the memory of a long run sampled by scripts/run_with_rss.sh, and print its summary.

    .venv/bin/python scripts/plot_rss.py rss.tsv --out docs/img/run80k_generate_rss.png

The TSV has one sample per line: unix time (s), summed RSS of the process tree (KiB), and any
further columns (ignored). Prints a Markdown table of the RSS (MiB) over each fifth of the run,
so that a flat memory profile (no growth from the first fifth to the last) can be read off.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def load(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(minutes since the first sample, RSS in MiB), each (S,)."""
    rows = [line.split("\t")[:2] for line in path.read_text().splitlines() if line.strip()]
    data = np.array(rows, dtype=float).reshape(-1, 2)
    if len(data) < 2:
        raise ValueError(f"{path}: expected at least 2 samples (time<TAB>KiB lines)")
    return (data[:, 0] - data[0, 0]) / 60.0, data[:, 1] / 1024.0


def summary(minutes: np.ndarray, mib: np.ndarray) -> str:
    """Markdown: min / median / max RSS over each fifth of the run (fewer parts when there
    are fewer than 5 samples)."""
    parts = min(5, len(mib))
    lines = ["| part of the run | minutes | RSS min / median / max (MiB) |", "|---|---|---|"]
    for i, part in enumerate(np.array_split(np.arange(len(mib)), parts)):
        m = mib[part]
        lines.append(f"| {i + 1}/{parts} | {minutes[part[0]]:.1f}-{minutes[part[-1]]:.1f} | "
                     f"{m.min():.0f} / {np.median(m):.0f} / {m.max():.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("tsv", type=Path)
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    p.add_argument("--title", default="resident memory of the process tree")
    args = p.parse_args(argv)
    try:
        minutes, mib = load(args.tsv)
    except (OSError, ValueError) as exc:
        print(f"plot_rss: {exc}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(minutes, mib, lw=1)
    ax.set(xlabel="minutes", ylabel="RSS (MiB)", title=args.title, ylim=(0, 1.15 * mib.max()))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    print(summary(minutes, mib))
    return 0


if __name__ == "__main__":
    sys.exit(main())
