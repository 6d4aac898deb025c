"""Shared fixtures: the real YCB sample meshes."""

from __future__ import annotations

from pathlib import Path

import pytest

YCB_SAMPLE = Path(__file__).parent / "data" / "ycb_sample" / "models"


@pytest.fixture(scope="session")
def ycb_sample() -> Path:
    return YCB_SAMPLE
