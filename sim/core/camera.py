"""Cameras: intrinsics, the OpenCV/OpenGL frame conversion, look-at poses, view sampling, and
the cameras ``--camera`` names or reads from a file.

Conventions (docs/design.md): camera frame is OpenCV (x right, y down, z forward); a camera pose
``T_world_cam`` maps camera to world coordinates; an object pose ``T_cam_obj`` maps object to
camera coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.core.errors import ConfigError

#: YCB-Video camera 1 (sequences 0000-0059), 640x480.
YCBV_CAMERA_1 = (1066.778, 1067.487, 312.9869, 241.3109)
#: YCB-Video camera 2 (sequences 0060 and above).
YCBV_CAMERA_2 = (1077.836, 1078.189, 323.7872, 279.6921)

#: Multiplying an OpenCV camera pose on the right by this gives the OpenGL camera pose
#: (y up, looking down -z); it is its own inverse.
OPENCV_TO_OPENGL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels, OpenCV convention (pixel (u, v) centred at integers)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int = 640
    height: int = 480

    @classmethod
    def ycbv(cls, camera: int = 1) -> Intrinsics:
        return cls(*(YCBV_CAMERA_1 if camera == 1 else YCBV_CAMERA_2))

    @classmethod
    def from_matrix(cls, K: np.ndarray, width: int, height: int) -> Intrinsics:
        K = np.asarray(K, float)
        return cls(K[0, 0], K[1, 1], K[0, 2], K[1, 2], int(width), int(height))

    @property
    def K(self) -> np.ndarray:
        """(3, 3) float intrinsic matrix."""
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points (metres) -> (N, 2) pixel coordinates (u, v)."""
        p = np.asarray(points_cam, float)
        return np.stack([self.fx * p[:, 0] / p[:, 2] + self.cx,
                         self.fy * p[:, 1] / p[:, 2] + self.cy], axis=1)


def opencv_to_opengl_pose(T_world_cam: np.ndarray) -> np.ndarray:
    """OpenCV camera pose (4, 4) -> the OpenGL camera pose pyrender expects (4, 4)."""
    return np.asarray(T_world_cam, float) @ OPENCV_TO_OPENGL


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 0.0, 1.0), roll: float = 0.0):
    """OpenCV camera pose (4, 4) at ``eye`` looking at ``target``, rolled by ``roll`` radians.

    The image's "up" (-y) points as close to world ``up`` as the view allows before the roll.
    """
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    if np.linalg.norm(x) < 1e-9:  # looking straight along up: any x will do
        x = np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


@dataclass(frozen=True)
class ViewSampler:
    """Viewpoints on a shell around a target, like YCB-Video's test set.

    distance : (min, max) metres from the look-at point.
    elevation : (min, max) degrees above the support plane.
    jitter : metres, the look-at point's random offset from the target centre (per axis).
    roll : degrees, the camera's random roll about its optical axis (uniform in +-roll).
    """

    distance: tuple[float, float] = (0.6, 1.25)
    elevation: tuple[float, float] = (5.0, 89.0)
    jitter: float = 0.03
    roll: float = 15.0

    def sample(self, rng: np.random.Generator, target: np.ndarray) -> np.ndarray:
        """One OpenCV camera pose (4, 4) in the world frame (z up) looking near ``target``."""
        d = rng.uniform(*self.distance)
        el = np.deg2rad(rng.uniform(*self.elevation))
        az = rng.uniform(0, 2 * np.pi)
        look = np.asarray(target, float) + rng.uniform(-self.jitter, self.jitter, 3)
        eye = look + d * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        return look_at(eye, look, roll=np.deg2rad(rng.uniform(-self.roll, self.roll)))


#: ``--camera``'s named cameras: YCB-Video's two (docs/design.md)
NAMED_CAMERAS = {"ycbv1": Intrinsics.ycbv(1), "ycbv2": Intrinsics.ycbv(2)}
#: ``--camera`` values that name cameras: each scene draws one of its set, evenly
CAMERA_SETS = {"ycbv1": ("ycbv1",), "ycbv2": ("ycbv2",), "ycbv": ("ycbv1", "ycbv2")}
FILE_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


def read_camera_file(path: str | Path) -> Intrinsics:
    """Intrinsics from a BOP ``camera.json`` (cx, cy, fx, fy, width, height, depth_scale) or a
    small JSON or YAML file with fx, fy, cx, cy, width and height; ConfigError naming the file
    and what is missing."""
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())  # JSON is YAML
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"--camera {path}: cannot read it ({exc.__class__.__name__})") \
            from None
    missing = [k for k in FILE_KEYS if not isinstance(data, dict) or k not in data]
    if missing:
        raise ConfigError(f"--camera {path}: expected {', '.join(FILE_KEYS)} (a BOP camera.json "
                          f"or a JSON/YAML file); missing {', '.join(missing)}")
    try:
        K = Intrinsics(*(float(data[k]) for k in FILE_KEYS[:4]), int(data["width"]),
                       int(data["height"]))
    except (TypeError, ValueError):
        raise ConfigError(f"--camera {path}: fx, fy, cx, cy must be numbers and width, height "
                          "integers") from None
    if min(K.fx, K.fy, K.width, K.height) <= 0:
        raise ConfigError(f"--camera {path}: focal lengths and image size must be positive")
    return K


def camera_choices(spec: str) -> dict[str, Intrinsics]:
    """The cameras a ``--camera`` value lets a scene draw from, by name: ``ycbv1``, ``ycbv2``,
    both for ``ycbv``, or the one of a file (named ``file``)."""
    if spec in CAMERA_SETS:
        return {name: NAMED_CAMERAS[name] for name in CAMERA_SETS[spec]}
    if not Path(spec).is_file():
        raise ConfigError(f"--camera {spec}: expected ycbv1, ycbv2, ycbv or a camera file "
                          "(BOP camera.json, or JSON/YAML with fx, fy, cx, cy, width, height)")
    return {"file": read_camera_file(spec)}
