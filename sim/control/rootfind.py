"""A root finder for a falling curve: where f(x) enters a band [lo, hi].

Occlusion control moves an occluder by an offset x away from the line of sight; the target's
occlusion O(x) falls from O(0) towards its natural value. ``regula_falsi`` finds an x whose
value lies in the band, aiming at the band's level, with the Illinois rule: on a smooth curve it
takes 2 to 4 evaluations where bisection takes 6 to 8 (each evaluation is a render).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple, Protocol


class Band(Protocol):
    """An interval [lo, hi] of accepted values with the value ``level`` aimed at."""

    @property
    def lo(self) -> float: ...

    @property
    def level(self) -> float: ...

    def contains(self, value: float) -> bool: ...


class Root(NamedTuple):
    """x with f(x) = value in the band."""

    x: float
    value: float


def regula_falsi(f: Callable[[float], float], x_max: float, f_at_max: float, band: Band,
                 max_steps: int) -> Root | None:
    """An x in [0, x_max] with f(x) in ``band``, or None.

    f(0) is evaluated first: in the band, x = 0 is the answer; below it, no x is (f is taken to
    fall with x). ``f_at_max`` = f(x_max) is known and not evaluated. Then regula falsi on
    f(x) - level with the Illinois rule (the retained end's value is halved when the same end
    is kept twice in a row), at most ``max_steps`` further evaluations of f. On a curve that
    does not fall monotonically it still returns only an x whose value is in the band.
    """
    a, fa = 0.0, f(0.0) - band.level
    if band.contains(fa + band.level):
        return Root(0.0, fa + band.level)
    if fa + band.level < band.lo:
        return None
    b, fb = x_max, f_at_max - band.level
    side = 0  # which end was kept last: 1 = a moved, -1 = b moved
    for _ in range(max_steps):
        m = (a * fb - b * fa) / (fb - fa) if fb != fa else (a + b) / 2
        fm = f(m) - band.level
        if band.contains(fm + band.level):
            return Root(m, fm + band.level)
        if fm > 0:
            a, fa = m, fm
            fb, side = (fb / 2, 1) if side == 1 else (fb, 1)
        else:
            b, fb = m, fm
            fa, side = (fa / 2, -1) if side == -1 else (fa, -1)
    return None
