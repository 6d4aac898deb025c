"""Real models: a YCB-Video ``models/`` folder or a BOP models folder, as catalogue assets.

YCB-Video: ``<name>/textured.obj`` (metres), ``points.xyz`` when present (else points sampled
on the surface), collision pieces from ``collision_vhacd.obj`` beside the mesh (one convex
piece per ``o`` group) or else from ``pybullet.vhacd`` (cached). BOP: ``obj_NNNNNN.ply`` in
millimetres with ``models_info.json`` giving the symmetries. The model's own frame is kept:
it is the frame its pose annotations refer to.

Symmetry of a model: the entry of ``models_info.json`` in the models folder when it has BOP's
``symmetries_discrete`` / ``symmetries_continuous`` (keyed by object name or class id), else the
YCB-Video declaration of its name (``sim.assets.ycbv_symmetry``), else none. Either is checked
against the mesh being loaded (``sim.assets.symmetry.check_symmetry``); one that does not map
the model onto itself is dropped with a warning.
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

from sim.assets.asset import Asset, AssetError, Symmetry
from sim.assets.builtin import BUILTIN_SPECS
from sim.assets.symmetry import check_symmetry
from sim.assets.ycbv_symmetry import YCBV_SYMMETRIES
from sim.core.quiet import output_to, quiet_import
from sim.core.ycbv_classes import FIRST_EXTRA_ID, YCBV_IDS

DENSITY = 500.0  # kg/m^3: an unknown model weighs its hull volume x density; known ones as YCB
POINTS = 2620


def load_models_folder(root: str | Path) -> list[Asset]:
    """All models of a YCB-Video or BOP models folder (``--assets DIR``)."""
    root = Path(root)
    if not root.is_dir():
        raise AssetError(f"--assets {root}: not a folder")
    if is_bop_folder(root):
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


def is_bop_folder(root: Path) -> bool:
    """Whether a models folder is BOP's (``obj_NNNNNN.ply``) rather than YCB-Video's."""
    return any(Path(root).glob("obj_*.ply"))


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
    symmetry = model_symmetry(folder.name, class_id, mesh, read_models_info(folder.parent), path)
    return Asset(folder.name, class_id, mesh, collision, mass, symmetry,
                 np.asarray(points, float), source=str(folder))


def read_models_info(models_dir: Path) -> dict:
    """``models_dir/models_info.json`` as a dict ({} when absent); AssetError when unreadable."""
    path = models_dir / "models_info.json"
    if not path.exists():
        return {}
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise AssetError(f"{path}: not a JSON file ({exc})") from exc
    if not isinstance(info, dict):
        raise AssetError(f"{path}: expected an object keyed by object id or name")
    return info


def model_symmetry(name: str, class_id: int, mesh: trimesh.Trimesh, info: dict,
                   path: Path) -> Symmetry:
    """The symmetry of a loaded model (module docstring), checked against ``mesh``."""
    entry = info.get(name, info.get(str(class_id), {}))
    if "symmetries_discrete" in entry or "symmetries_continuous" in entry:
        try:
            symmetry, origin = _bop_symmetry(entry), "models_info.json"
        except (KeyError, TypeError, ValueError) as exc:
            raise AssetError(f"{path.parent / 'models_info.json'}: bad symmetry entry of "
                             f"{name} ({exc.__class__.__name__}: {exc})") from exc
    elif name in YCBV_SYMMETRIES:
        symmetry, origin = YCBV_SYMMETRIES[name].resolve(mesh), "YCB-Video declaration"
    else:
        return Symmetry()
    if symmetry.kind == "none":
        return symmetry
    check = check_symmetry(mesh, symmetry.discrete, symmetry.axis)
    if not check.passed:
        warnings.warn(f"{path}: the {origin} of {name} ({symmetry.describe()}) does not map "
                      f"the model onto itself (mean surface distance {check.error * 1e3:.2f} mm"
                      f" > {check.tolerance * 1e3:.2f} mm); loading it without symmetry",
                      stacklevel=3)
        return Symmetry()
    return symmetry


def _load_bop(root: Path) -> list[Asset]:
    info = read_models_info(root)
    assets = []
    for path in sorted(root.glob("obj_*.ply")):
        obj_id = int(re.findall(r"\d+", path.stem)[0])
        mesh = _load_mesh(path)
        mesh.apply_scale(1e-3)  # BOP models are in millimetres
        points, _ = trimesh.sample.sample_surface(mesh, POINTS, seed=obj_id)
        collision = _collision_pieces(root / f"{path.stem}_vhacd.obj", mesh, path)
        symmetry = model_symmetry(path.stem, obj_id, mesh, info, path)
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
    return Symmetry(np.stack(discrete), None if axis is None else axis / np.linalg.norm(axis))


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
    """The convex pieces of ``mesh`` by pybullet's V-HACD, cached by the mesh's content. What
    V-HACD prints (its usage text, its progress) goes to ``<digest>.out`` beside its log
    ``<digest>.log``, never to the terminal; a failure is one AssetError naming both."""
    pybullet = quiet_import("pybullet")
    digest = hashlib.sha256(mesh.vertices.tobytes() + mesh.faces.tobytes()).hexdigest()[:16]
    cache = Path(os.environ.get("ROTSIM_CACHE", Path.home() / ".cache" / "rotsim")) / "vhacd"
    cache.mkdir(parents=True, exist_ok=True)
    out = cache / f"{digest}.obj"
    if not out.exists():
        src = cache / f"{digest}-in.obj"
        mesh.export(src)
        tmp = cache / f"{digest}-{os.getpid()}.obj"
        log = cache / f"{digest}.log"
        with output_to(log.with_suffix(".out")):
            pybullet.vhacd(str(src), str(tmp), str(log), resolution=50000)
        if not tmp.exists():
            raise AssetError(f"{mesh_path}: convex decomposition (pybullet.vhacd) failed; "
                             f"see {log} and {log.with_suffix('.out')}")
        tmp.replace(out)
        src.unlink()
    return out


def _mass(collision: list[np.ndarray]) -> float:
    volume = sum(trimesh.convex.convex_hull(p).volume for p in collision)
    return float(max(volume * DENSITY, 0.01))
