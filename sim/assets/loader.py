"""Real models: a YCB-Video ``models/`` folder or a BOP models folder, as catalogue assets.

YCB-Video: ``<name>/textured.obj`` (metres), ``points.xyz`` when present (else points sampled
on the surface), collision pieces from ``collision_vhacd.obj`` beside the mesh (one convex
piece per ``o`` group) or else from ``pybullet.vhacd`` (cached). BOP: ``obj_NNNNNN.ply`` in
millimetres with ``models_info.json`` giving the symmetries. The model's own frame is kept:
it is the frame its pose annotations refer to.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import warnings
from pathlib import Path

import numpy as np
import trimesh

from sim.assets.asset import Asset, Symmetry
from sim.assets.builtin import BUILTIN_SPECS
from sim.catalog import FIRST_EXTRA_ID, YCBV_IDS

DENSITY = 500.0  # kg/m^3: an unknown model weighs its hull volume x density; known ones as YCB
POINTS = 2620


class AssetError(ValueError):
    """A model that cannot be used: names the file and the reason."""


def load_models_folder(root: str | Path) -> list[Asset]:
    """All models of a YCB-Video or BOP models folder (``--assets DIR``)."""
    root = Path(root)
    if not root.is_dir():
        raise AssetError(f"--assets {root}: not a folder")
    if (root / "models_info.json").exists() or list(root.glob("obj_*.ply")):
        return _load_bop(root)
    folders = sorted(p.parent for p in root.glob("*/textured.obj"))
    if not folders:
        raise AssetError(f"--assets {root}: expected <name>/textured.obj (YCB-Video) or "
                         "obj_NNNNNN.ply with models_info.json (BOP); found neither")
    next_id = FIRST_EXTRA_ID
    assets = []
    for folder in folders:
        class_id = YCBV_IDS.get(folder.name)
        if class_id is None:
            class_id, next_id = next_id, next_id + 1
        assets.append(load_ycbv_model(folder, class_id))
    return assets


def load_ycbv_model(folder: Path, class_id: int) -> Asset:
    """One YCB-Video model folder (``textured.obj``, optional ``points.xyz``)."""
    path = folder / "textured.obj"
    _warn_missing_textures(path)
    mesh = _load_mesh(path)
    xyz = folder / "points.xyz"
    if xyz.exists():
        points = np.loadtxt(xyz, dtype=float).reshape(-1, 3)
    else:
        points, _ = trimesh.sample.sample_surface(mesh, POINTS, seed=class_id)
    collision = _collision_pieces(folder / "collision_vhacd.obj", mesh, path)
    mass = BUILTIN_SPECS[folder.name][1] if folder.name in BUILTIN_SPECS else _mass(collision)
    return Asset(folder.name, class_id, mesh, collision, mass, Symmetry(),
                 np.asarray(points, float), source=str(folder))


def _load_bop(root: Path) -> list[Asset]:
    info_path = root / "models_info.json"
    info = json.loads(info_path.read_text()) if info_path.exists() else {}
    assets = []
    for path in sorted(root.glob("obj_*.ply")):
        obj_id = int(re.findall(r"\d+", path.stem)[0])
        mesh = _load_mesh(path)
        mesh.apply_scale(1e-3)  # BOP models are in millimetres
        points, _ = trimesh.sample.sample_surface(mesh, POINTS, seed=obj_id)
        collision = _collision_pieces(root / f"{path.stem}_vhacd.obj", mesh, path)
        symmetry = _bop_symmetry(info.get(str(obj_id), {}))
        assets.append(Asset(f"obj_{obj_id:06d}", obj_id, mesh, collision, _mass(collision),
                            symmetry, points, source=str(root)))
    return assets


def _bop_symmetry(entry: dict) -> Symmetry:
    discrete = [np.eye(3)]
    for flat in entry.get("symmetries_discrete", []):
        R = np.asarray(flat, float).reshape(4, 4)[:3, :3]
        if not np.allclose(R, np.eye(3)):
            discrete.append(R)
    continuous = entry.get("symmetries_continuous", [])
    axis = np.asarray(continuous[0]["axis"], float) if continuous else None
    return Symmetry(np.stack(discrete), axis)


def _load_mesh(path: Path) -> trimesh.Trimesh:
    if not path.exists():
        raise AssetError(f"{path}: mesh file is missing")
    if path.stat().st_size == 0:
        raise AssetError(f"{path}: mesh file is empty")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds
        raise AssetError(f"{path}: cannot read mesh ({exc.__class__.__name__}: {exc})") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise AssetError(f"{path}: mesh has no faces")
    return mesh


def _warn_missing_textures(obj_path: Path) -> None:
    for mtl in re.findall(r"^mtllib\s+(.+)$", obj_path.read_text(errors="replace"), re.M):
        mtl_path = obj_path.parent / mtl.strip()
        if not mtl_path.exists():
            warnings.warn(f"{obj_path}: material file {mtl_path.name} is missing", stacklevel=3)
            continue
        for tex in re.findall(r"^\s*map_Kd\s+(.+)$", mtl_path.read_text(errors="replace"), re.M):
            if not (obj_path.parent / tex.strip()).exists():
                warnings.warn(f"{obj_path}: texture {tex.strip()} is missing; using the "
                              "material colour", stacklevel=3)


def _collision_pieces(vhacd_obj: Path, mesh: trimesh.Trimesh, mesh_path: Path) -> list:
    """Convex pieces from a V-HACD OBJ beside the mesh, else computed (and cached)."""
    if not vhacd_obj.exists():
        vhacd_obj = _cached_vhacd(mesh, mesh_path)
    return _obj_pieces(vhacd_obj)


def _obj_pieces(path: Path) -> list[np.ndarray]:
    """Vertices of each ``o`` group of an OBJ file: (V, 3) arrays, one per convex piece."""
    pieces: list[list[list[float]]] = [[]]
    for line in path.read_text().splitlines():
        if line.startswith("o ") and pieces[-1]:
            pieces.append([])
        elif line.startswith("v "):
            pieces[-1].append([float(x) for x in line.split()[1:4]])
    out = [np.asarray(p, float) for p in pieces if len(p) >= 4]
    if not out:
        raise AssetError(f"{path}: no convex pieces (no vertices)")
    return out


def _cached_vhacd(mesh: trimesh.Trimesh, mesh_path: Path) -> Path:
    import pybullet

    digest = hashlib.sha256(mesh.vertices.tobytes() + mesh.faces.tobytes()).hexdigest()[:16]
    cache = Path(os.environ.get("ROTSIM_CACHE", Path.home() / ".cache" / "rotsim")) / "vhacd"
    cache.mkdir(parents=True, exist_ok=True)
    out = cache / f"{digest}.obj"
    if not out.exists():
        src = cache / f"{digest}-in.obj"
        mesh.export(src)
        tmp = cache / f"{digest}-{os.getpid()}.obj"
        pybullet.vhacd(str(src), str(tmp), str(cache / "vhacd.log"), resolution=50000)
        if not tmp.exists():
            raise AssetError(f"{mesh_path}: convex decomposition (pybullet.vhacd) failed")
        tmp.replace(out)
        src.unlink()
    return out


def _mass(collision: list[np.ndarray]) -> float:
    volume = sum(trimesh.convex.convex_hull(p).volume for p in collision)
    return float(max(volume * DENSITY, 0.01))
