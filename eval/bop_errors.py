"""BOP's pose errors, as the BOP toolkit defines them (thodan/bop_toolkit,
``bop_toolkit_lib/pose_error.py``, ``misc.py``, ``visibility.py``), and the BOP 2019+
protocol's thresholds (the toolkit's ``eval_bop19_pose.py`` and ``eval_calc_scores.py`` in
its ``scripts`` folder).

Units are ours, not the toolkit's millimetres: metres for points, translations, depth,
diameters and ``delta``, pixels for MSPD, degrees for re. Every error is invariant to the unit
as long as all lengths share it, so the recalls are the toolkit's.

- re: the angle of R_est R_gt^-1 (degrees), te: |t_gt - t_est|;
- MSSD: min over the symmetries S of max over the model's vertices of the 3D distance between
  the vertex at the estimate and at the symmetric ground truth (R_gt S_R, R_gt S_t + t_gt);
- MSPD: the same with the 2D distance of the projections by K (pixels);
- VSD: over the union of the visibility masks of the model rendered at both poses (``bop19``
  mode: a pixel without depth counts as visible), the fraction of pixels outside the
  intersection or whose distances (not z-depths) differ by ``tau`` or more.
"""

from __future__ import annotations

import math

import numpy as np

#: BOP19's thresholds of correctness (``eval_bop19_pose.py``): MSSD in fractions of the
#: diameter, MSPD in pixels at an image width of 640 (the error is scaled by 640 / width,
#: ``eval_calc_scores.py``), VSD's misalignment tolerances tau (fractions of the diameter) and
#: its thresholds on the error. A pose is correct when its error is below the threshold.
MSSD_THRESHOLDS = np.arange(0.05, 0.51, 0.05)
MSPD_THRESHOLDS = np.arange(5, 51, 5).astype(float)
VSD_TAUS = np.arange(0.05, 0.51, 0.05)
VSD_THRESHOLDS = np.arange(0.05, 0.51, 0.05)
VSD_DELTA = 0.015  # metres: the visibility tolerance (15 mm on every dataset but ITODD)
MSPD_WIDTH = 640.0
#: ``max_sym_disc_step``: the largest step, as a fraction of the diameter, that the vertex
#: farthest from a continuous symmetry axis travels between two discretised rotations
MAX_SYM_DISC_STEP = 0.01


def axis_rotation(angle: float, axis: np.ndarray) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about ``axis`` (normalised here), as the toolkit's
    ``transform.rotation_matrix``."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    c, s = math.cos(angle), math.sin(angle)
    cross = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return c * np.eye(3) + (1.0 - c) * np.outer(a, a) + s * cross


def symmetry_transformations(info: dict, length_scale: float = 1e-3,
                             max_sym_disc_step: float = MAX_SYM_DISC_STEP
                             ) -> tuple[np.ndarray, np.ndarray]:
    """The symmetry transformations of a ``models_info.json`` entry, as
    ``misc.get_symmetry_transformations``: the identity and every ``symmetries_discrete``
    (flattened 4x4), each combined with every rotation of each ``symmetries_continuous``
    ({axis, offset}) discretised in ceil(pi / max_sym_disc_step) equal steps of a full turn.

    ``length_scale`` converts the entry's translations and offsets (millimetres in BOP) to
    metres. Returns R (S, 3, 3) and t (S, 3) metres, x -> R x + t."""
    discrete = [(np.eye(3), np.zeros(3))]
    for flat in info.get("symmetries_discrete", []):
        T = np.reshape(np.asarray(flat, float), (4, 4))
        discrete.append((T[:3, :3], T[:3, 3] * length_scale))
    continuous = []
    for sym in info.get("symmetries_continuous", []):
        offset = np.asarray(sym["offset"], float) * length_scale
        steps = int(np.ceil(np.pi / max_sym_disc_step))
        for i in range(steps):
            R = axis_rotation(i * 2.0 * np.pi / steps, np.asarray(sym["axis"], float))
            continuous.append((R, -R @ offset + offset))
    pairs = ([(Rc @ Rd, Rc @ td + tc) for Rd, td in discrete for Rc, tc in continuous]
             if continuous else discrete)
    return np.stack([R for R, _ in pairs]), np.stack([t for _, t in pairs])


def re_deg(R_est: np.ndarray, R_gt: np.ndarray) -> float:
    """Rotation error (degrees): acos of (trace(R_est R_gt^-1) - 1) / 2, clipped to [-1, 1]."""
    cos = 0.5 * (np.trace(R_est @ np.linalg.inv(R_gt)) - 1.0)
    return math.degrees(math.acos(min(1.0, max(-1.0, float(cos)))))


def te(t_est: np.ndarray, t_gt: np.ndarray) -> float:
    """Translation error: |t_gt - t_est| (the unit of the translations)."""
    return float(np.linalg.norm(np.asarray(t_gt, float) - np.asarray(t_est, float)))


def _symmetric_gt(vertices: np.ndarray, R_gt: np.ndarray, t_gt: np.ndarray,
                  symmetries: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(S, V, 3): the vertices at the ground truth composed with each symmetry."""
    R_s, t_s = symmetries
    R = R_gt @ R_s  # (S, 3, 3)
    t = t_s @ R_gt.T + t_gt  # (S, 3)
    return np.einsum("sij,vj->svi", R, vertices) + t[:, None, :]


def mssd(R_est: np.ndarray, t_est: np.ndarray, R_gt: np.ndarray, t_gt: np.ndarray,
         vertices: np.ndarray, symmetries: tuple[np.ndarray, np.ndarray]) -> float:
    """Maximum Symmetry-aware Surface Distance (the unit of the vertices): ``vertices``
    (V, 3) in the object frame, ``symmetries`` as ``symmetry_transformations`` returns."""
    est = vertices @ R_est.T + t_est
    gt = _symmetric_gt(vertices, R_gt, t_gt, symmetries)
    return float(np.linalg.norm(gt - est[None], axis=2).max(axis=1).min())


def project(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(N, 2) pixel coordinates of (..., N, 3) camera-frame points by K (``misc.project_pts``:
    divided by z whatever its sign)."""
    p = points @ K.T
    return p[..., :2] / p[..., 2:3]


def mspd(R_est: np.ndarray, t_est: np.ndarray, R_gt: np.ndarray, t_gt: np.ndarray,
         K: np.ndarray, vertices: np.ndarray, symmetries: tuple[np.ndarray, np.ndarray]
         ) -> float:
    """Maximum Symmetry-aware Projection Distance (pixels) by the (3, 3) intrinsics K."""
    est = project(vertices @ R_est.T + t_est, K)
    gt = project(_symmetric_gt(vertices, R_gt, t_gt, symmetries), K)
    return float(np.linalg.norm(gt - est[None], axis=2).max(axis=1).min())


def spheres_overlap(t_est: np.ndarray, t_gt: np.ndarray, diameter: float) -> bool:
    """Whether the bounding spheres at the two poses overlap: MSSD is ``inf`` when not, as in
    ``eval_calc_errors.py``."""
    return te(t_est, t_gt) < diameter


def sphere_projections_overlap(t_est: np.ndarray, t_gt: np.ndarray, radius: float) -> bool:
    """``misc.overlapping_sphere_projections``: whether the (approximate) image discs of two
    spheres of ``radius`` centred at the translations overlap; VSD is 1 for every tau when
    not."""
    if t_est[2] == 0 or t_gt[2] == 0:
        return False
    gap = np.linalg.norm((t_est / t_est[2])[:2] - (t_gt / t_gt[2])[:2])
    return bool(gap < radius * (1.0 / t_est[2] + 1.0 / t_gt[2]))


def distance_image(depth: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(H, W) float64 distance from the camera centre of each pixel's point, from a z-depth
    image (0 stays 0), as ``misc.depth_im_to_dist_im_fast``."""
    h, w = depth.shape
    xs, ys = np.meshgrid(np.arange(w), np.arange(h))
    X = (xs - K[0, 2]) / np.float64(K[0, 0]) * depth
    Y = (ys - K[1, 2]) / np.float64(K[1, 1]) * depth
    return np.sqrt(X ** 2 + Y ** 2 + depth.astype(np.float64) ** 2)


def visible_mask(dist_test: np.ndarray, dist_model: np.ndarray, delta: float) -> np.ndarray:
    """``visibility._estimate_visib_mask`` in ``bop19`` mode: the model's pixels whose distance
    is at most ``delta`` behind the scene's, or where the scene has no depth."""
    diff = dist_model.astype(np.float32) - dist_test.astype(np.float32)
    return ((diff <= delta) | (dist_test == 0)) & (dist_model > 0)


def vsd(depth_test: np.ndarray, depth_est: np.ndarray, depth_gt: np.ndarray, K: np.ndarray,
        diameter: float, delta: float = VSD_DELTA, taus: np.ndarray = VSD_TAUS
        ) -> np.ndarray:
    """Visible Surface Discrepancy, one value per tau (``pose_error.vsd``, step cost, distances
    normalised by the diameter): the (H, W) z-depths of the test image and of the model
    rendered alone at the estimated and at the true pose (0 = nothing), in one unit with
    ``diameter`` and ``delta``. Returns (len(taus),) in [0, 1]."""
    dist_test = distance_image(depth_test, K)
    dist_gt, dist_est = distance_image(depth_gt, K), distance_image(depth_est, K)
    visib_gt = visible_mask(dist_test, dist_gt, delta)
    visib_est = visible_mask(dist_test, dist_est, delta) | (visib_gt & (dist_est > 0))
    inter, union = visib_gt & visib_est, visib_gt | visib_est
    union_count = int(union.sum())
    if union_count == 0:
        return np.ones(len(taus))
    outside = union_count - int(inter.sum())
    dists = np.abs(dist_gt[inter] - dist_est[inter]) / diameter
    return np.array([(np.count_nonzero(dists >= tau) + outside) / union_count for tau in taus])
