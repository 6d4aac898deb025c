"""Real RGB-D frames and their rough object boxes, read and checked.

A frames folder holds ``NNNNNN-color.png`` (8-bit RGB) and ``NNNNNN-depth.png`` (16-bit depth,
metres = value x ``depth_scale`` / 1000 of its BOP ``camera.json``; 0 = no depth), the layout of
PoseCNN's demo images (tests/data/real_frames/README.md). The boxes file maps frame ids to
object names to ``[x0, y0, x1, y1]`` pixel boxes: ``{"000001": {"drill": [45, 250, 280, 368]}}``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sim.core.camera import Intrinsics
from sim.core.errors import ConfigError

Box = tuple[int, int, int, int]  # x0, y0, x1, y1: pixel columns and rows, x1 and y1 excluded


class LabelError(ConfigError):
    """Bad input to sim-annotate: the message names the flag or file and what was expected."""


@dataclass(frozen=True)
class RealFrame:
    """One real RGB-D frame: rgb (H, W, 3) uint8; depth (H, W) float32 z-depth in metres, 0
    where the sensor gave none; the camera's intrinsics."""

    frame_id: str
    rgb: np.ndarray
    depth: np.ndarray
    camera: Intrinsics


@dataclass(frozen=True)
class CameraFile:
    """A BOP camera.json: intrinsics and depth_scale (millimetres per depth unit)."""

    intrinsics: Intrinsics
    depth_scale: float

    @classmethod
    def read(cls, path: str | Path) -> CameraFile:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
            K = np.asarray(data["cam_K"], float).reshape(3, 3)
            camera = Intrinsics.from_matrix(K, int(data["width"]), int(data["height"]))
            return cls(camera, float(data.get("depth_scale", 1.0)))
        except FileNotFoundError:
            raise LabelError(f"--camera {path}: no such file") from None
        except (ValueError, KeyError, TypeError) as exc:
            raise LabelError(f"--camera {path}: expected a BOP camera.json with cam_K (9 "
                             f"numbers), width, height and depth_scale ({exc})") from None


def read_frame(folder: Path, frame_id: str, camera: CameraFile) -> RealFrame:
    """Frame ``frame_id`` of a frames folder; LabelError naming the file that is missing or
    not of the expected kind."""
    colour_path, depth_path = folder / f"{frame_id}-color.png", folder / f"{frame_id}-depth.png"
    rgb = cv2.imread(str(colour_path), cv2.IMREAD_COLOR)
    depth = cv2.imread(str(depth_path), cv2.IMREAD_UNCHANGED)
    if rgb is None:
        raise LabelError(f"--frames: {colour_path}: expected an 8-bit colour PNG")
    if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
        raise LabelError(f"--frames: {depth_path}: expected a 16-bit single-channel PNG")
    shape = (camera.intrinsics.height, camera.intrinsics.width)
    if depth.shape != shape or rgb.shape[:2] != shape:
        raise LabelError(f"--frames: frame {frame_id} is {depth.shape[1]}x{depth.shape[0]}, "
                         f"the camera file says {shape[1]}x{shape[0]}")
    metres = depth.astype(np.float32) * np.float32(camera.depth_scale / 1000.0)
    return RealFrame(frame_id, cv2.cvtColor(rgb, cv2.COLOR_BGR2RGB), metres, camera.intrinsics)


def read_boxes(path: str | Path, camera: Intrinsics) -> dict[str, dict[str, Box]]:
    """frame id -> object name -> box, in the file's order; LabelError naming the entry that
    is not a box inside the image."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise LabelError(f"--boxes {path}: no such file") from None
    except json.JSONDecodeError as exc:
        raise LabelError(f"--boxes {path}: not JSON ({exc})") from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise LabelError(f"--boxes {path}: expected {{frame id: {{object: [x0, y0, x1, y1]}}}}")
    boxes: dict[str, dict[str, Box]] = {}
    for frame_id, objects in data.items():
        boxes[frame_id] = {}
        for name, box in objects.items():
            ok = (isinstance(box, list) and len(box) == 4
                  and all(isinstance(x, int) for x in box))
            if ok:
                x0, y0, x1, y1 = box
                ok = 0 <= x0 < x1 <= camera.width and 0 <= y0 < y1 <= camera.height
            if not ok:
                raise LabelError(f"--boxes {path}: frame {frame_id} object {name}: expected "
                                 f"[x0, y0, x1, y1] integers with 0 <= x0 < x1 <= "
                                 f"{camera.width} and 0 <= y0 < y1 <= {camera.height}, got "
                                 f"{box!r}")
            boxes[frame_id][name] = tuple(box)
    return boxes
