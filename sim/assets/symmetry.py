"""Rotation groups used to declare object symmetries (3x3 matrices, object frame)."""

from __future__ import annotations

import numpy as np

IDENTITY = np.eye(3)[None]
ROT_X_180 = np.diag([1.0, -1.0, -1.0])
ROT_Y_180 = np.diag([-1.0, 1.0, -1.0])
ROT_Z_180 = np.diag([-1.0, -1.0, 1.0])
ROT_Z_90 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])

#: A box with three different side lengths: half turns about each axis.
BOX_GROUP = np.stack([np.eye(3), ROT_X_180, ROT_Y_180, ROT_Z_180])
#: A cylinder about z (its continuous part is the axis): the flip that swaps its ends.
CYLINDER_FLIP = np.stack([np.eye(3), ROT_X_180])
#: A square prism along z: quarter turns about z, and each combined with the flip about x.
SQUARE_PRISM_GROUP = np.stack(
    [np.linalg.matrix_power(ROT_Z_90, k) @ f for f in (np.eye(3), ROT_X_180) for k in range(4)]
)
