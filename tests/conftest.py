"""Shared fixtures: the real YCB sample meshes, seeded generators."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).parent / "data"
YCB_SAMPLE = DATA / "ycb_sample" / "models"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def ycb_sample() -> Path:
    return YCB_SAMPLE
