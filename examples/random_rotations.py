"""The floor every method should clear: uniformly random rotations, one per segment.

    eval-run --model examples.random_rotations:factory --data DIR --object drill

Seeded by the segment's position, so a run is repeatable.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def factory(object_name: str, model_points: np.ndarray):
    """predict(segments): a uniformly random (3, 3) rotation for each segment."""

    def predict(segments: list[np.ndarray]) -> np.ndarray:
        return Rotation.random(len(segments), random_state=0).as_matrix().reshape(-1, 3, 3)

    return predict
