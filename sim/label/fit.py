"""An object's pose in a real frame: many-start ICP against the real points, ranked by
rendering the model and comparing with the real depth.

1. Starts: ``starts`` rotations drawn uniformly (seeded), each placed so that the model's
   centre lies behind the segment's centroid by a quarter of the model's size.
2. ICP (point to point, Besl & McKay 1992), symmetric and trimmed: the model's points that face
   the camera pair with their nearest real points, the real points with their nearest model
   points, pairs farther than a gate left out; the gate shrinks 40 -> 20 -> 10 -> 5 mm.
3. Ranking: each end pose is rendered (depth) and scored by the truncated mean absolute depth
   difference over the rendered silhouette and the segment (``render_cost``): a real point
   that the model does not cover, or a model pixel whose real depth lies elsewhere, costs
   ``TRUNCATION``. The least cost is the fit.
4. Uniqueness: the least cost among end poses more than ``DISTINCT_DEG`` from the fit (modulo
   the model's symmetries) over the fit's cost is ``ambiguity_ratio``; a pose is a trustworthy
   pseudo ground truth when it is well above 1 (at least ``UNAMBIGUOUS_RATIO``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from sim.assets import Asset
from sim.assets.registration import DISTINCT_DEG, kabsch
from sim.core.camera import Intrinsics
from sim.label.frames import RealFrame
from sim.render.renderer import Renderer, to_render_mesh

GATES = (0.04, 0.02, 0.01, 0.005)  # metres, ICP_STEPS iterations each
ICP_STEPS = 8
TRUNCATION = 0.02  # metres: the most a pixel costs in render_cost
MODEL_SAMPLES = 3000
SEGMENT_SAMPLES = 2000
UNAMBIGUOUS_RATIO = 1.5


@dataclass(frozen=True)
class PoseFit:
    """A fitted pose and how well and how uniquely it fits.

    pose: (4, 4) float64, model -> camera (metres). cost: render_cost of the pose (metres).
    runner_up_cost: the least cost of an end pose more than DISTINCT_DEG from it (inf when
    every start ended at the fit). runner_up_angle: that pose's angle from the fit (degrees).
    """

    pose: np.ndarray
    cost: float
    runner_up_cost: float
    runner_up_angle: float

    @property
    def ambiguity_ratio(self) -> float:
        return self.runner_up_cost / self.cost

    @property
    def unambiguous(self) -> bool:
        return self.ambiguity_ratio >= UNAMBIGUOUS_RATIO


class ModelDepth:
    """Depth renders of one model alone at camera poses (one OpenGL context)."""

    def __init__(self, camera: Intrinsics, asset: Asset):
        self._renderer = Renderer(camera)
        self._node = self._renderer.add(to_render_mesh(asset.mesh), np.eye(4))

    def __call__(self, pose: np.ndarray) -> np.ndarray:
        """(H, W) float32 z-depth (metres, 0 off the model) of the model at ``pose``."""
        self._renderer.set_pose(self._node, pose)
        return self._renderer.instances(np.eye(4), [self._node])[1]

    def close(self) -> None:
        self._renderer.close()


def symmetric_angle(R_a: np.ndarray, R_b: np.ndarray, asset: Asset) -> float:
    """Degrees between two (3, 3) rotations of ``asset``, modulo its symmetries: the least over
    its discrete group, and for a continuous symmetry the angle between the turned axes."""
    best = 180.0
    for S in asset.symmetry.discrete:
        R = R_a @ S
        if asset.symmetry.axis is not None:
            axis = np.asarray(asset.symmetry.axis, float)
            cos = (R @ axis) @ (R_b @ axis) / (axis @ axis)
        else:
            cos = (np.trace(R.T @ R_b) - 1.0) / 2.0
        best = min(best, float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    return best


def render_cost(real: np.ndarray, rendered: np.ndarray, segment: np.ndarray) -> float:
    """Truncated mean absolute depth difference (metres) over the pixels of the rendered
    silhouette with real depth and of the segment; a segment pixel off the silhouette costs
    TRUNCATION. real, rendered: (H, W) z-depth in metres; segment: (H, W) bool."""
    silhouette = (rendered > 0) & (real > 0)
    error = np.minimum(np.abs(real - rendered), TRUNCATION)
    pixels = silhouette | segment
    error[~silhouette] = TRUNCATION
    return float(error[pixels].mean())


def fit_pose(frame: RealFrame, segment: np.ndarray, asset: Asset, depth_of: ModelDepth,
             starts: int = 200, seed: int = 0) -> PoseFit:
    """The pose of ``asset`` that explains the real points of ``segment`` ((H, W) bool) best."""
    rng = np.random.default_rng(seed)
    v, u = np.nonzero(segment)
    z = frame.depth[v, u].astype(np.float64)
    K = frame.camera
    real = np.stack([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z], axis=1)
    real = real[rng.choice(len(real), min(len(real), SEGMENT_SAMPLES), replace=False)]
    points, faces = trimesh.sample.sample_surface(asset.mesh, MODEL_SAMPLES, seed=seed)
    normals = asset.mesh.face_normals[faces]
    model = _Model(np.asarray(points, float), np.asarray(normals, float), real)
    centroid = real.mean(axis=0)
    behind = centroid / np.linalg.norm(centroid) * 0.25 * asset.extents.max()
    ends = []
    for R in Rotation.random(starts, random_state=seed).as_matrix():
        t = centroid + behind - R @ model.centre
        ends.append(model.icp(R, t))
    costs = np.array([render_cost(frame.depth, depth_of(_pose(R, t)), segment)
                      for R, t in ends])
    best = int(np.argmin(costs))
    angles = np.array([symmetric_angle(ends[best][0], R, asset) for R, _ in ends])
    distinct = angles > DISTINCT_DEG
    runner_up = int(np.argmin(np.where(distinct, costs, np.inf))) if distinct.any() else None
    return PoseFit(_pose(*ends[best]), float(costs[best]),
                   float(costs[runner_up]) if runner_up is not None else float("inf"),
                   float(angles[runner_up]) if runner_up is not None else 0.0)


class _Model:
    """Model points (object frame) with their normals, and the segment's points (camera frame),
    with a nearest-neighbour tree on each."""

    def __init__(self, points: np.ndarray, normals: np.ndarray, real: np.ndarray):
        self.points, self.normals, self.real = points, normals, real
        self.centre = points.mean(axis=0)
        self._model_tree, self._real_tree = cKDTree(points), cKDTree(real)

    def icp(self, R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        for gate in GATES:
            for _ in range(ICP_STEPS):
                moved = self.points @ R.T + t
                facing = np.einsum("ij,ij->i", self.normals @ R.T, moved) < 0
                d_mr, i_mr = self._real_tree.query(moved[facing], distance_upper_bound=gate)
                d_rm, i_rm = self._model_tree.query((self.real - t) @ R,
                                                    distance_upper_bound=gate)
                near_mr, near_rm = np.isfinite(d_mr), np.isfinite(d_rm)
                if near_mr.sum() + near_rm.sum() < 3:
                    return R, t
                src = np.concatenate([self.points[facing][near_mr], self.points[i_rm[near_rm]]])
                dst = np.concatenate([self.real[i_mr[near_mr]], self.real[near_rm]])
                R, t = kabsch(src, dst)
        return R, t


def _pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, t
    return pose
