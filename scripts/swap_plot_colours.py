"""Swap two colours in a plot image made before eval-run's fixed colours (eval/report.py
``method_colours``): every pixel is taken as white plus a mix of the two colours, solved for
by least squares, and redrawn with the colours exchanged; pixels that are no such mix (text,
axes, grid) are left alone.

    .venv/bin/python scripts/swap_plot_colours.py docs/img/run80k_test_error_vs_occlusion.png

Colours default to matplotlib's C0 and C1 (PN's and DG's). Writes the image in place (--out to
write elsewhere) and prints how many pixels changed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

C0, C1 = (31, 119, 180), (255, 127, 14)  # matplotlib's tab:blue and tab:orange, RGB
WHITE = np.array([255.0, 255.0, 255.0])
MAX_RESIDUAL = 6.0  # RGB units: farther from every mix of the two is not a mix


def swap(image: np.ndarray, a=C0, b=C1) -> tuple[np.ndarray, int]:
    """(H, W, 3) uint8 RGB with colours a and b exchanged, and the pixels changed."""
    basis = np.stack([np.array(a, float) - WHITE, np.array(b, float) - WHITE], axis=1)  # 3x2
    d = image.reshape(-1, 3).astype(float) - WHITE
    weights, *_ = np.linalg.lstsq(basis, d.T, rcond=None)  # (2, N)
    residual = np.linalg.norm(basis @ weights - d.T, axis=0)
    mixed = (residual <= MAX_RESIDUAL) & (weights.min(axis=0) >= -0.05) & (
        weights.sum(axis=0) > 0.03)
    swapped = WHITE + (basis[:, ::-1] @ weights).T
    out = d + WHITE
    out[mixed] = swapped[mixed]
    return np.clip(np.round(out), 0, 255).astype(np.uint8).reshape(image.shape), int(mixed.sum())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("image")
    p.add_argument("--out", help="write here instead of in place")
    args = p.parse_args(argv)
    bgr = cv2.imread(args.image, cv2.IMREAD_COLOR)
    if bgr is None:
        print(f"swap_plot_colours: {args.image}: not an image", file=sys.stderr)
        return 2
    rgb, changed = swap(bgr[..., ::-1])
    cv2.imwrite(args.out or args.image, rgb[..., ::-1])
    print(f"{Path(args.out or args.image)}: {changed} pixels recoloured")
    return 0


if __name__ == "__main__":
    sys.exit(main())
