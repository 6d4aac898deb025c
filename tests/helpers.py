"""Small scenes built by hand for the rendering and occlusion tests, and the repository's
paths."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np
import trimesh

from sim.assets import Asset, Symmetry
from sim.scene.clutter import Scene, SupportBox

#: the repository's root, and the tests' data (copies of real files in their exact formats)
ROOT = Path(__file__).resolve().parent.parent
TEST_DATA = ROOT / "tests" / "data"
#: three real RGB-D frames, their rough boxes and their annotation (its README)
REAL_FRAMES = TEST_DATA / "real_frames"


def box_asset(size, rgb=(200, 50, 50), name="box", class_id=30) -> Asset:
    mesh = trimesh.creation.box(size)
    mesh.visual.face_colors = [*rgb, 255]
    return Asset(name, class_id, mesh, [np.asarray(mesh.vertices)], 0.1, Symmetry(),
                 np.asarray(mesh.vertices))


def translation(x, y, z) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def hand_scene(assets, poses) -> Scene:
    """A scene with the given objects at the given world poses and a far-away support."""
    far = SupportBox(np.array([0.01, 0.01, 0.01]), np.array([0.0, 0.0, -50.0]))
    return Scene(list(assets), np.stack(poses), np.array([True] + [False] * (len(assets) - 1)),
                 [far], (0.5, 0.5, 0.5), "table", 0)


def triangle_soup(n: int, rng: np.random.Generator) -> trimesh.Trimesh:
    """``n`` small random triangles (both sides) spread over the view at about 0.6 m: many
    silhouette edges, so many pixel centres close to an edge."""
    centres = np.column_stack([rng.uniform(-0.25, 0.25, n), rng.uniform(-0.2, 0.2, n),
                               np.full(n, 0.6)])
    vertices = (centres[:, None, :] + rng.normal(scale=0.006, size=(n, 3, 3)) * [1, 1, 0]
                + rng.uniform(0, 0.01, (n, 3, 1)) * [0, 0, 1]).reshape(-1, 3)
    faces = np.arange(3 * n).reshape(-1, 3)
    return trimesh.Trimesh(vertices, np.vstack([faces, faces[:, ::-1]]), process=False)


def script_main(script: str):
    """``main`` of the tool ``scripts/<SCRIPT>.py``, to call in the test's process (a script
    run as a command costs seconds of imports; one call in each test stays a command)."""
    spec = importlib.util.spec_from_file_location(f"scripts_{script}",
                                                  ROOT / "scripts" / f"{script}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it executes
    spec.loader.exec_module(module)
    return module.main


def study_name(script: str) -> str:
    """``studies.NN_topic.SCRIPT``, the module name of the study script
    ``studies/*/SCRIPT.py`` (its folder's name begins with a number: imported by name)."""
    path = next((ROOT / "studies").glob(f"*/{script}.py"))
    return f"studies.{path.parent.name}.{script}"


def study_module(script: str):
    """The module of the study script ``studies/*/SCRIPT.py``."""
    return importlib.import_module(study_name(script))


def study_command(script: str) -> list[str]:
    """The command line that runs the study script from the repository's root, as its
    write-up says: ``python -m studies.NN_topic.SCRIPT``."""
    return [sys.executable, "-m", study_name(script)]


def samples_csv(path: Path, rows: list[tuple]) -> Path:
    """A samples.csv of (method, frame_id, group, occlusion, rot_err_deg[, rot_err_sym_deg])
    rows (the symmetry-aware error the plain one where not given)."""
    from eval.results import Score
    from eval.samples import write_samples

    write_samples(path, [Score(m, f, g, "", "035_power_drill", o, True, e, sym[0] if sym else e)
                         for m, f, g, o, e, *sym in rows])
    return path
