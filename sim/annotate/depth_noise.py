"""Depth sensor noise in the style of Kinect / Xtion models (off by default, seeded): the
``edge-dropout`` model of ``--depth-noise`` (sim/annotate/depth_models.py names the others).

- axial noise: Gaussian with sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2 metres (Nguyen, Izadi and
  Lovell, 2012), growing with distance squared;
- missing depth at depth edges (a jump of more than ``edge_jump`` metres to a 4-neighbour), each
  dropped with probability ``edge_drop``;
- missing depth at grazing angles: where the surface normal (from depth gradients) is more than
  ``max_angle_deg`` from the viewing ray.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from sim.core.camera import Intrinsics


@dataclass(frozen=True)
class DepthNoise:
    """The ``edge-dropout`` model of ``--depth-noise`` (the only one before the
    structured-light model): ``apply`` adds its noise and drops."""

    edge_jump: float = 0.02
    edge_drop: float = 0.7
    max_angle_deg: float = 78.0

    name = "edge-dropout"
    uses_colour = False

    def params(self) -> dict:
        return asdict(self)

    @staticmethod
    def axial_sigma(z: np.ndarray | float) -> np.ndarray:
        """Standard deviation (metres) of the axial noise at z-depth ``z`` (metres):
        0.0012 + 0.0019 (z - 0.4)^2, in z's precision, in one buffer."""
        sigma = np.asarray(np.subtract(z, 0.4))
        np.square(sigma, out=sigma)
        sigma *= 0.0019
        sigma += 0.0012
        return sigma

    def apply(self, depth: np.ndarray, K: Intrinsics, rng: np.random.Generator,
              colour: np.ndarray | None = None) -> np.ndarray:
        """(H, W) float32 z-depth in metres (0 = none) -> noisy depth, 0 where dropped.
        ``colour`` is not used."""
        z = depth.astype(np.float32)
        valid = z > 0
        grazing = self.grazing(z, K)
        # depth edges: a jump to any 4-neighbour (background counts as a jump)
        pad = np.pad(z, 1, mode="edge")
        jump = np.zeros_like(valid)
        for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
            jump |= np.abs(pad[dy:dy + z.shape[0], dx:dx + z.shape[1]] - z) > self.edge_jump
        edge = jump & (rng.random(z.shape) < self.edge_drop)
        noisy = z + rng.standard_normal(z.shape).astype(np.float32) * self.axial_sigma(z)
        noisy[~valid | grazing | edge] = 0.0
        return noisy.astype(np.float32)

    def grazing(self, z: np.ndarray, K: Intrinsics) -> np.ndarray:
        """(H, W) bool: where the surface normal (the cross product of the back-projected
        depth's central differences, np.gradient's) is more than ``max_angle_deg`` from the
        viewing ray. float32."""
        h, w = z.shape
        rays_x = ((np.arange(w, dtype=np.float32) - np.float32(K.cx)) / np.float32(K.fx))
        rays_y = ((np.arange(h, dtype=np.float32) - np.float32(K.cy)) / np.float32(K.fy))
        x = rays_x[None, :] * z
        y = rays_y[:, None] * z
        xu, yu, zu = (np.gradient(c, axis=1) for c in (x, y, z))
        xv, yv, zv = (np.gradient(c, axis=0) for c in (x, y, z))
        nx = yu * zv - zu * yv
        ny = zu * xv - xu * zv
        nz = xu * yv - yu * xv
        dot = np.abs(nx * x + ny * y + nz * z)
        norms = np.sqrt((nx * nx + ny * ny + nz * nz) * (x * x + y * y + z * z))
        return dot < np.float32(np.cos(np.deg2rad(self.max_angle_deg))) * (norms + 1e-12)
