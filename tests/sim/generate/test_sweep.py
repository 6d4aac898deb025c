"""The sweep's plan (sim/generate/sweep.py): each level's generator config, and the fallback
rule."""

from pathlib import Path

import pytest

from sim.core.errors import ConfigError
from sim.generate.config import GenerateConfig
from sim.generate.sweep import FALLBACK_OUTSIDE, SweepConfig, needs_fallback, run_sweep


def test_level_config_sets_band_mode_frames_and_folder():
    base = GenerateConfig(objects=("drill",), seed=2, distractors=(2, 3))
    sweep = SweepConfig(base, (0.0, 0.3), 5, 0.025, Path("sw"))
    level = sweep.level_config(0.3, "resting")
    assert level.occlusion == pytest.approx((0.275, 0.325))
    assert (level.occluder, level.frames, level.out) == ("resting", 5, "sw/O_0.30")
    assert (level.seed, level.distractors) == (2, (2, 3))  # the rest is the base's
    assert sweep.level_config(0.0, "auto").occlusion == (0.0, 0.025)


def test_fallback_only_above_zero_and_past_the_limit():
    assert needs_fallback({"n": 10, "within_tolerance": 1 - FALLBACK_OUTSIDE - 0.01}, 0.3, 0.025)
    assert not needs_fallback({"n": 10, "within_tolerance": 0.0}, 0.02, 0.025)
    assert not needs_fallback({"n": 0}, 0.3, 0.025)


def test_a_sweep_of_another_tolerance_is_refused(tmp_path):
    base = GenerateConfig(objects=("drill",))
    generated = []
    sweep = SweepConfig(base, (0.0,), 1, 0.025, tmp_path / "sw")
    (tmp_path / "sw").mkdir()
    (tmp_path / "sw" / "sweep.json").write_text('{"tolerance": 0.05, "levels": []}')
    with pytest.raises(ConfigError, match="an existing sweep with tolerance 0.05"):
        run_sweep(sweep, ["sim-sweep"], generated.append)
    assert generated == []
