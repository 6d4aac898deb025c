"""Rigid registration of a scanned model to a built-in one: the transform from the scan's frame
to the built-in's, with its residual and whether it is unique.

Many-start ICP (point to point, Kabsch/Umeyama without scale; Besl & McKay 1992) between points
sampled on the two surfaces, symmetric: each iteration pairs every point of either set with its
nearest neighbour in the other. The 24 starts: the scan's principal axes onto the built-in's,
composed with the 24 rotations of the cube (so that a start lies within 45 degrees of any
rotation), each from the centroid match. The best start (least symmetric mean point
distance) is the answer; the best start that ends more than ``DISTINCT_DEG`` away from it is the
runner-up, and ``ratio`` (runner-up residual / best residual) says how unique the answer is: an
asymmetric object's wrong poses leave clearly larger residuals (ratio well above 1). The final
residual is measured on the surfaces (``sim.core.geometry.surface_distance``): the scan's points
to the built-in mesh and the built-in's points to the transformed scan.

``write_registered`` copies a YCB-Video model folder with every vertex (``v``), normal (``vn``)
and model point (``points.xyz``) moved into the built-in frame, texture coordinates, faces and
materials unchanged, and writes ``registration.json`` beside it: the transform, the residuals,
and the points hashes of the built-in, of the scan and of the registered model, which ``eval-run
--registration`` checks before it scores a model of one on test scenes of the other.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from itertools import permutations, product
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from sim.core.geometry import surface_distance

#: Two registrations are different answers when their rotations differ by more than this.
DISTINCT_DEG = 20.0
ICP_ITERATIONS = 60


@dataclass(frozen=True)
class SurfaceResidual:
    """Distances (metres) of one set of surface points to the other surface."""

    mean: float
    p90: float
    max: float

    @classmethod
    def of(cls, d: np.ndarray) -> SurfaceResidual:
        return cls(float(d.mean()), float(np.percentile(d, 90)), float(d.max()))


@dataclass(frozen=True)
class Registration:
    """The scan-to-built-in transform and how well and how uniquely it fits.

    transform: (4, 4) float64, scan frame -> built-in frame (metres). scan_to_builtin /
    builtin_to_scan: surface residuals in each direction. runner_up_mean: the symmetric mean
    point distance (metres) of the best start ending more than DISTINCT_DEG from the answer,
    runner_up_angle_deg its rotation's distance from the answer's; ratio: runner_up_mean over
    the answer's symmetric mean point distance (``fit_mean``)."""

    transform: np.ndarray
    scan_to_builtin: SurfaceResidual
    builtin_to_scan: SurfaceResidual
    fit_mean: float
    runner_up_mean: float
    runner_up_angle_deg: float
    starts: int

    @property
    def ratio(self) -> float:
        return self.runner_up_mean / self.fit_mean

    def to_json(self) -> dict:
        mm = lambda r: {k: round(1000 * v, 3) for k, v in r.__dict__.items()}  # noqa: E731
        return {"transform": self.transform.round(9).tolist(),
                "scan_to_builtin_mm": mm(self.scan_to_builtin),
                "builtin_to_scan_mm": mm(self.builtin_to_scan),
                "fit_mean_mm": round(1000 * self.fit_mean, 3),
                "runner_up_mean_mm": round(1000 * self.runner_up_mean, 3),
                "runner_up_angle_deg": round(self.runner_up_angle_deg, 2),
                "uniqueness_ratio": round(self.ratio, 3), "starts": self.starts}


def cube_rotations() -> np.ndarray:
    """(24, 3, 3): the proper rotations of the cube (signed permutation matrices, det +1)."""
    out = []
    for perm in permutations(range(3)):
        for signs in product((1, -1), repeat=3):
            R = np.zeros((3, 3))
            R[range(3), perm] = signs
            if np.linalg.det(R) > 0:
                out.append(R)
    return np.array(out)


def principal_frame(points: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose columns are the points' principal axes (largest variance first)."""
    _, vecs = np.linalg.eigh(np.cov(points.T))
    R = vecs[:, ::-1]
    return R * np.sign(np.linalg.det(R))


def kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) minimising sum |R a_i + t - b_i|^2 over rotations (a, b: (N, 3) paired)."""
    ca, cb = a.mean(0), b.mean(0)
    U, _, Vt = np.linalg.svd((a - ca).T @ (b - cb))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def icp(scan: np.ndarray, builtin: np.ndarray, tree: cKDTree, R: np.ndarray, t: np.ndarray,
        iterations: int = ICP_ITERATIONS) -> tuple[np.ndarray, np.ndarray, float]:
    """Symmetric point-to-point ICP from (R, t): the refined (R, t) and the symmetric mean
    nearest-neighbour distance (metres)."""
    for _ in range(iterations):
        moved = scan @ R.T + t
        d_sb, i_sb = tree.query(moved)
        d_bs, i_bs = cKDTree(moved).query(builtin)
        src = np.concatenate([scan, scan[i_bs]])
        dst = np.concatenate([builtin[i_sb], builtin])
        R_new, t_new = kabsch(src, dst)
        converged = np.allclose(R_new, R, atol=1e-7) and np.allclose(t_new, t, atol=1e-8)
        R, t = R_new, t_new
        if converged:
            break
    moved = scan @ R.T + t
    err = 0.5 * (tree.query(moved)[0].mean() + cKDTree(moved).query(builtin)[0].mean())
    return R, t, float(err)


def register(scan_mesh, builtin_mesh, samples: int = 3000, seed: int = 0) -> Registration:
    """The rigid transform taking ``scan_mesh`` (a ``trimesh.Trimesh``, metres) onto
    ``builtin_mesh``, from many ICP starts (module docstring)."""
    import trimesh

    scan, _ = trimesh.sample.sample_surface(scan_mesh, samples, seed=seed)
    builtin, _ = trimesh.sample.sample_surface(builtin_mesh, samples, seed=seed + 1)
    scan, builtin = np.asarray(scan, np.float64), np.asarray(builtin, np.float64)
    tree = cKDTree(builtin)
    Ps, Pb = principal_frame(scan), principal_frame(builtin)
    results = []
    for C in cube_rotations():
        R0 = Pb @ C @ Ps.T
        t0 = builtin.mean(0) - R0 @ scan.mean(0)
        results.append(icp(scan, builtin, tree, R0, t0))
    results.sort(key=lambda r: r[2])
    R, t, fit = results[0]
    angles = [Rotation.from_matrix(r[0] @ R.T).magnitude() * 180 / np.pi for r in results]
    distinct = [(r, a) for r, a in zip(results, angles) if a > DISTINCT_DEG]
    runner, runner_angle = distinct[0] if distinct else ((R, t, np.inf), 0.0)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    moved_vertices = scan_mesh.vertices @ R.T + t
    return Registration(
        T, SurfaceResidual.of(surface_distance(builtin_mesh.vertices, builtin_mesh.faces,
                                               scan @ R.T + t)),
        SurfaceResidual.of(surface_distance(moved_vertices, scan_mesh.faces, builtin)),
        fit, float(runner[2]), float(runner_angle), len(results))


REGISTRATION_FILE = "registration.json"


def transform_obj(src: Path, dst: Path, T: np.ndarray) -> None:
    """An OBJ file with its ``v`` lines moved by ``T`` and its ``vn`` lines rotated; every other
    line (texture coordinates, faces, materials, groups) as it was."""
    R, t = T[:3, :3], T[:3, 3]
    out = []
    for line in src.read_text().splitlines():
        head = line.split(maxsplit=1)[0] if line.strip() else ""
        if head in ("v", "vn"):
            values = line.split()[1:]
            xyz = np.array(values[:3], float)
            xyz = R @ xyz + t if head == "v" else R @ xyz
            line = " ".join([head, *(f"{x:.9g}" for x in xyz), *values[3:]])
        out.append(line)
    dst.write_text("\n".join(out) + "\n")


def write_registered(scan_folder: Path, out_root: Path, registration: Registration,
                     builtin_points_hash: str, scan_points_hash: str) -> Path:
    """``out_root/<name>/``: the scan's YCB-Video model folder in the built-in frame, with
    registration.json (module docstring). Returns the new folder."""
    from sim.assets.loader import load_models_folder

    scan_folder, T = Path(scan_folder), registration.transform
    dst = Path(out_root) / scan_folder.name
    dst.mkdir(parents=True, exist_ok=True)
    for f in sorted(scan_folder.iterdir()):
        if f.suffix == ".obj":
            transform_obj(f, dst / f.name, T)
        elif f.name == "points.xyz":
            pts = np.loadtxt(f, dtype=float).reshape(-1, 3)
            np.savetxt(dst / f.name, pts @ T[:3, :3].T + T[:3, 3], fmt="%.9g")
        elif f.is_file() and f.name != REGISTRATION_FILE:
            shutil.copy2(f, dst / f.name)
    (registered,) = [a for a in load_models_folder(out_root) if a.name == scan_folder.name]
    doc = {"scan": str(scan_folder), "name": scan_folder.name,
           "builtin_points_hash": builtin_points_hash, "scan_points_hash": scan_points_hash,
           "registered_points_hash": registered.points_hash(), **registration.to_json()}
    (dst / REGISTRATION_FILE).write_text(json.dumps(doc, indent=1) + "\n")
    return dst
