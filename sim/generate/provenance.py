"""What made a dataset: the versions of the packages that change its data and the depth sensor
model's parameters, and the check that a resumed run is made by the same ones.

A dataset resumed after an upgrade would mix two geometries (manifold3d 4.0 triangulates the
built-in objects differently from 3.x, so the same seed gives other model points and scenes):
``sim-generate`` compares the versions recorded in the manifest with the installed ones
(``version_changes``) and the OpenGL renderer string, and stops on a difference unless the user
allows it (``--allow-version-change``, recorded in the manifest).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata

#: the distributions whose version can change the generated data (meshes, physics, rendering,
#: random streams, the depth sensor models' OpenCV draws), as their metadata names them
DATA_PACKAGES = ("manifold3d", "trimesh", "pybullet", "pyrender-maintained", "PyOpenGL",
                 "opencv-python-headless", "numpy", "scipy")
#: the manifest key of the OpenGL renderer string, compared like a package version
GL_RENDERER = "gl_renderer"


@dataclass(frozen=True)
class VersionChange:
    """One package (or the GL renderer) whose version differs from the dataset's record."""

    package: str
    recorded: str | None
    installed: str | None

    def describe(self) -> str:
        return f"{self.package} {self.recorded or 'absent'} (now {self.installed or 'absent'})"

    def to_json(self) -> dict:
        return {"package": self.package, "recorded": self.recorded, "installed": self.installed}


def installed_versions(packages: tuple[str, ...] = DATA_PACKAGES) -> dict[str, str | None]:
    """``{distribution: version}`` of the installed packages, None for one that is absent."""
    out: dict[str, str | None] = {}
    for name in packages:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def version_changes(recorded: dict[str, str | None], installed: dict[str, str | None]
                    ) -> list[VersionChange]:
    """The entries of ``installed`` whose value differs from ``recorded``'s. A key that
    ``recorded`` lacks (a manifest written before it was recorded) is not a change."""
    return [VersionChange(name, recorded[name], now) for name, now in installed.items()
            if name in recorded and recorded[name] != now]


def parameter_changes(recorded: dict, now: dict) -> list[VersionChange]:
    """The parameters of a model described as ``{"name": ..., "params": {...}}`` (the
    manifest's ``depth_noise_model``) that differ between ``recorded`` and ``now``, one
    VersionChange each, named "MODEL KEY" (None where one side lacks the key: a parameter
    added since, such as structured-light's ``version``)."""
    old, new = recorded.get("params", {}), now.get("params", {})
    return [VersionChange(f"{now['name']} {key}", _text(old.get(key)), _text(new.get(key)))
            for key in {**old, **new}
            if old.get(key) != new.get(key)]


def _text(value) -> str | None:
    return None if value is None else str(value)


def probe_gl_renderer(timeout_s: float = 60.0) -> str | None:
    """The OpenGL renderer string a worker would get (the same platform, from the environment),
    read in a child process so that this one creates no GL context; None when no context can
    be made (the workers then fail with their own, named error)."""
    import subprocess
    import sys

    code = ("import sim.render.platform; sim.render.platform.select_platform(); "
            "from sim.render.pyrender_adapter import Offscreen; r = Offscreen(8, 8); "
            "print(r.renderer_name()); r.delete()")
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired):
        return None
    lines = done.stdout.strip().splitlines()
    return lines[-1] if done.returncode == 0 and lines else None
