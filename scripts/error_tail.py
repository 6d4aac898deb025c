"""The shape of a method's errors at low O (< 0.2) in eval-run's samples.csv: median, 90th
percentile and the shares over 30, 90 and 150 degrees (docs/learning.md, "Table 1 in full").

    .venv/bin/python scripts/error_tail.py reports/table1/pn_drill_real-scan/samples.csv
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from eval.samples import SamplesError, read_samples


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: error_tail.py SAMPLES_CSV", file=sys.stderr)
        return 2
    try:
        scores = read_samples(Path(argv[0]))
    except SamplesError as exc:
        print(f"error_tail: {exc}", file=sys.stderr)
        return 2
    err = np.array([s.rot_err_deg for s in scores])
    occ = np.clip([s.occlusion for s in scores], 0, 1)
    e = err[(occ < 0.2) & np.isfinite(err)]
    print(f"low O: n {len(e)}, median {np.median(e):.1f}, 90 % {np.percentile(e, 90):.1f}, "
          + ", ".join(f"over {t}: {100 * np.mean(e > t):.1f} %" for t in (30, 90, 150)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
