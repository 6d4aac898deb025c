"""Depth sensor noise in the style of Kinect / Xtion models (off by default, seeded).

- axial noise: Gaussian with sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (Nguyen, Izadi and
  Lovell, 2012), growing with distance squared;
- missing depth at depth edges (a jump of more than ``edge_jump`` metres to a 4-neighbour), each
  dropped with probability ``edge_drop``;
- missing depth at grazing angles: where the surface normal (from depth gradients) is more than
  ``max_angle_deg`` from the viewing ray.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.core.camera import Intrinsics


@dataclass(frozen=True)
class DepthNoise:
    edge_jump: float = 0.02
    edge_drop: float = 0.7
    max_angle_deg: float = 78.0

    @staticmethod
    def axial_sigma(z: np.ndarray) -> np.ndarray:
        """Standard deviation (metres) of the axial noise at z-depth ``z`` (metres)."""
        return 0.0012 + 0.0019 * (z - 0.4) ** 2

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator) -> np.ndarray:
        """(H, W) float32 z-depth in metres (0 = none) -> noisy depth, 0 where dropped."""
        z = depth.astype(np.float32)
        valid = z > 0
        # grazing angles: normal from the back-projected depth gradients
        v, u = np.mgrid[0:z.shape[0], 0:z.shape[1]]
        x = (u - K.cx) / K.fx * z
        y = (v - K.cy) / K.fy * z
        pts = np.stack([x, y, z], axis=-1)
        du = np.gradient(pts, axis=1)
        dv = np.gradient(pts, axis=0)
        normal = np.cross(du, dv)
        cos = np.abs(np.sum(normal * pts, axis=-1)) / (
            np.linalg.norm(normal, axis=-1) * np.linalg.norm(pts, axis=-1) + 1e-12)
        grazing = cos < np.cos(np.deg2rad(self.max_angle_deg))
        # depth edges: a jump to any 4-neighbour (background counts as a jump)
        pad = np.pad(z, 1, mode="edge")
        jump = np.zeros_like(valid)
        for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
            jump |= np.abs(pad[dy:dy + z.shape[0], dx:dx + z.shape[1]] - z) > self.edge_jump
        edge = jump & (rng.random(z.shape) < self.edge_drop)
        noisy = z + rng.standard_normal(z.shape).astype(np.float32) * self.axial_sigma(z)
        noisy[~valid | grazing | edge] = 0.0
        return noisy.astype(np.float32)
