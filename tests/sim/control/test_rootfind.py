"""The root finder of occlusion control on seeded random curves, against a dense grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from sim.control.rootfind import regula_falsi

STEPS = 12


@dataclass(frozen=True)
class Band:
    lo: float
    hi: float
    level: float

    def contains(self, value: float) -> bool:
        return self.lo <= value <= self.hi


class Counted:
    """A curve that counts its evaluations."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, x: float) -> float:
        self.calls += 1
        return float(self.f(x))


def monotone_curve(rng: np.random.Generator):
    """f falling from f0 in (0.5, 1] to 0 at x_max: a random positive mix of sigmoid steps."""
    x_max = rng.uniform(0.05, 0.5)
    centres = rng.uniform(0.1, 0.9, 4) * x_max
    widths = rng.uniform(0.02, 0.2, 4) * x_max
    weights = rng.dirichlet(np.ones(4)) * rng.uniform(0.5, 1.0)

    def f(x):
        steps = 1 / (1 + np.exp((np.asarray(x)[..., None] - centres) / widths))
        at_0 = 1 / (1 + np.exp(-centres / widths))
        at_max = 1 / (1 + np.exp((x_max - centres) / widths))
        return ((steps - at_max) / (at_0 - at_max) * weights).sum(-1)

    return f, x_max


def non_monotone_curve(rng: np.random.Generator):
    """A falling curve plus bumps: f(0) high, f(x_max) = 0, rises and falls between."""
    g, x_max = monotone_curve(rng)
    k = rng.integers(1, 5)
    centres, amp = rng.uniform(0.1, 0.9, k) * x_max, rng.uniform(-0.15, 0.15, k)
    width = 0.05 * x_max

    def f(x):
        x = np.asarray(x)
        bump = (amp * np.exp(-((x[..., None] - centres) / width) ** 2)).sum(-1)
        return g(x) + bump * np.sin(np.pi * x / x_max) ** 2

    return f, x_max


@pytest.mark.parametrize("make", [monotone_curve, non_monotone_curve])
def test_every_crossing_curve_gives_an_offset_in_the_band(make):
    rng = np.random.default_rng(7)
    found = 0
    for _ in range(200):
        f, x_max = make(rng)
        level = rng.uniform(0.05, 0.45)
        band = Band(level - 0.025, level + 0.025, level)
        curve = Counted(f)
        root = regula_falsi(curve, x_max, float(f(x_max)), band, STEPS)
        assert curve.calls <= STEPS + 1
        # f(0) >= 0.5 lies above the band and f(x_max) = 0 below it: the curve crosses it
        assert root is not None
        found += 1
        assert 0.0 <= root.x <= x_max
        assert root.value == pytest.approx(float(f(root.x)), abs=1e-12)
        assert band.contains(root.value)
        if make is monotone_curve:  # the one interval where f is in the band
            grid = np.linspace(0, x_max, 20001)
            inside = grid[(f(grid) >= band.lo) & (f(grid) <= band.hi)]
            assert inside.min() - 1e-4 * x_max <= root.x <= inside.max() + 1e-4 * x_max
    assert found == 200  # every such curve crosses the band, and 12 steps reach it


def test_monotone_curves_take_few_evaluations():
    """The Illinois rule's point: on smooth falling curves, a handful of evaluations."""
    rng = np.random.default_rng(11)
    calls = []
    for _ in range(200):
        f, x_max = monotone_curve(rng)
        curve = Counted(f)
        assert regula_falsi(curve, x_max, 0.0, Band(0.275, 0.325, 0.3), STEPS) is not None
        calls.append(curve.calls)
    assert np.median(calls) <= 5


def test_start_in_band_or_below_it():
    band = Band(0.275, 0.325, 0.3)
    assert regula_falsi(lambda x: 0.3, 1.0, 0.0, band, STEPS) == (0.0, 0.3)
    curve = Counted(lambda x: 0.2)
    assert regula_falsi(curve, 1.0, 0.0, band, STEPS) is None and curve.calls == 1
