"""The generator's driver: plan (resume) the shards, run them on a backend, write the manifest.

Resume is the default: shards that pass their check (sidecar, size, sha256, frame count) are
kept; missing, damaged or stale ones are regenerated. Only the driver writes ``manifest.json``:
at the start (status ``running``, so a crashed run can be resumed and checked against its
config hash) and at the end (status ``complete``), and, at the end, the dataset's scene file
from its shards' records.
"""

from __future__ import annotations

import errno
import json
import os
import platform
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from sim.annotate.depth_models import describe
from sim.core.errors import ConfigError
from sim.dataset.scene_file import FILE_NAME, write_scene_file
from sim.dataset.shards import (
    check_shard,
    sha256_file,
    shard_name,
    shard_scenes,
    sidecar_path,
    temporary_path,
)
from sim.generate.config import GenerateConfig
from sim.generate.provenance import (
    DATA_PACKAGES,
    GL_RENDERER,
    VersionChange,
    installed_versions,
    parameter_changes,
    probe_gl_renderer,
    version_changes,
)
from sim.generate.worker import ShardFailure

#: the versions a manifest records: those that change the data, and h5py (the files)
RECORDED_PACKAGES = (*DATA_PACKAGES, "h5py")


class GenerateError(RuntimeError):
    """A run that cannot go on (disk full, a worker failed): the message says what to do."""


@dataclass(frozen=True)
class Plan:
    """What a run has to do: the shards to (re)generate, each with its reason ("missing",
    "sha256 mismatch (damaged)", ...), out of the dataset's ``num_shards``."""

    todo: tuple[int, ...]
    reasons: dict[int, str]
    num_shards: int

    @property
    def kept(self) -> list[int]:
        """The complete shards a resume keeps."""
        todo = set(self.todo)
        return [k for k in range(self.num_shards) if k not in todo]


def plan(config: GenerateConfig) -> Plan:
    """The run's Plan for ``config.out``; raises ConfigError when the folder holds a dataset
    of another config, or more frames than asked for."""
    out = Path(config.out)
    manifest = out / "manifest.json"
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if old.get("config_hash") != config.hash():
            changed = sorted(k for k, v in config.data_config().items()
                             if old.get("config", {}).get(k) != _jsonable(v))
            raise ConfigError(
                f"--out {out}: holds a dataset made with another config (hash "
                f"{old.get('config_hash')} != {config.hash()}; differs in "
                f"{', '.join(changed) or 'defaults'}); use a new --out or the same options")
        made, making = old.get("replayed_from", {}).get("sha256"), replay_source(config)
        if made != (making and making["sha256"]):
            def kind(sha: str | None) -> str:
                return f"a replay of the scene file of sha256 {sha[:16]}" if sha else \
                    "simulated"
            raise ConfigError(f"--out {out}: holds a dataset {kind(made)}; this run's would "
                              f"be {kind(making and making['sha256'])}: use a new --out")
        if old.get("frames", 0) > config.frames:
            raise ConfigError(f"--frames {config.frames}: {out} already holds "
                              f"{old['frames']} frames; ask for at least that many")
    todo, reasons = [], {}
    for k in range(config.num_shards):
        check = check_shard(out / shard_name(k), config.shard_frames(k))
        if not check.ok:
            todo.append(k)
            reasons[k] = check.reason
    return Plan(tuple(todo), reasons, config.num_shards)


def check_versions(config: GenerateConfig, kept: int, allow: bool) -> list[VersionChange]:
    """Compare the dataset's recorded versions (``DATA_PACKAGES``, the GL renderer and the
    depth sensor model's parameters) with this install's before a resume adds to its ``kept``
    complete shards. A difference raises ConfigError, one line naming each package and both
    versions, unless ``allow``; the changes are returned (for the manifest). Nothing is
    compared when no shard is kept; a package the manifest does not record (one written before
    it was recorded) is not compared, nor is the renderer when no GL context can be made to ask
    (the workers then fail on their own)."""
    old = _read_manifest(Path(config.out) / "manifest.json")
    if kept == 0 or old is None:
        return []
    changes = version_changes(old.get("versions", {}), installed_versions())
    if old.get("depth_noise_model"):  # the sensor model's parameters, recorded since it was named
        changes += parameter_changes(old["depth_noise_model"], describe(config.depth_noise))
    if old.get(GL_RENDERER):
        now = probe_gl_renderer()
        if now is not None:
            changes += version_changes({GL_RENDERER: old[GL_RENDERER]}, {GL_RENDERER: now})
    if changes and not allow:
        raise ConfigError(
            f"--out {config.out}: its {kept} complete shards were made with "
            f"{'; '.join(c.describe() for c in changes)}: resuming would mix data of both; "
            "install the versions it was made with, use a new --out, or pass "
            "--allow-version-change to go on (recorded in its manifest)")
    return changes


def write_manifest(config: GenerateConfig, command: list[str], status: str,
                   gl_renderer: str = "", allowed_change: dict | None = None,
                   generating: bool = True) -> Path:
    """Write ``manifest.json`` atomically: provenance and the shard list (complete shards).
    ``versions`` and ``depth_noise_model`` are this install's when the run generates shards
    (``generating``), else the ones recorded there; ``gl_renderer`` is kept as recorded unless
    given. The record of version changes allowed on resume (``allowed_version_changes``) is
    carried over, with ``allowed_change`` appended."""
    out = Path(config.out)
    old = _read_manifest(out / "manifest.json") or {}
    allowed = list(old.get("allowed_version_changes", []))
    if allowed_change:
        allowed.append(allowed_change)
    versions = {"python": platform.python_version(), **installed_versions(RECORDED_PACKAGES)}
    depth_model = describe(config.depth_noise)
    if not generating:
        versions = old.get("versions", versions)
        depth_model = old.get("depth_noise_model", depth_model)
    # the renderer: the one given (an allowed change), else the one recorded, else the first
    # shard's
    gl_renderer = gl_renderer or old.get(GL_RENDERER, "")
    shards = []
    for k in range(config.num_shards):
        side = sidecar_path(out / shard_name(k))
        if side.exists():
            info = json.loads(side.read_text())
            shards.append({"name": shard_name(k), "frames": info["frames"],
                           "sha256": info["sha256"], "bytes": info["bytes"]})
            gl_renderer = gl_renderer or info.get("gl_renderer", "")
    from sim.assets import load_catalog

    catalog = load_catalog(config.assets)
    manifest = {
        "schema": "rotsim.dataset/1",
        "status": status,
        "command": command,
        "config": config.data_config(),
        "config_hash": config.hash(),
        "depth_noise_model": depth_model,
        "frames": config.frames,
        "frames_per_shard": config.frames_per_shard,
        "compression": config.compression,
        "classes": catalog.class_table(),
        "shards": shards,
        "versions": versions,
        GL_RENDERER: gl_renderer,
        "git_revision": _git_revision(),
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if allowed:
        manifest["allowed_version_changes"] = allowed
    if config.scenes is not None:
        manifest["replayed_from"] = replay_source(config)
    path = out / "manifest.json"
    tmp = temporary_path(path)
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, path)
    return path


def run(config: GenerateConfig, command: list[str],
        on_frames: Callable[[int], None] = lambda n: None,
        on_plan: Callable[[Plan], None] = lambda plan: None,
        allow_version_change: bool = False) -> list[int]:
    """Plan, generate what is missing, write the manifest; returns the shards generated.
    A resume made by other versions than the kept shards is refused unless
    ``allow_version_change`` (``check_versions``)."""
    work = plan(config)
    todo, kept = list(work.todo), work.kept
    changes = check_versions(config, len(kept), allow_version_change) if todo else []
    on_plan(work)
    Path(config.out).mkdir(parents=True, exist_ok=True)
    _clean_temporaries(Path(config.out))
    allowed = {"written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
               "frames_before": sum(config.shard_frames(k) for k in kept),
               "changes": [c.to_json() for c in changes]} if changes else None
    # the renderer of an allowed change is the dataset's from now on (its first shards'
    # sidecars still name the old one)
    renderer = next((c.installed for c in changes if c.package == GL_RENDERER), "") or ""
    write_manifest(config, command, "running", gl_renderer=renderer, allowed_change=allowed,
                   generating=bool(todo))
    try:
        if config.backend == "ray":
            from sim.generate.backends.ray_backend import run_ray

            run_ray(config, todo, on_frames)
        else:
            from sim.generate.backends.local import run_local

            run_local(config, todo, on_frames)
    except (ShardFailure, OSError) as exc:
        done = len(plan(config).kept)
        if exc.errno == errno.ENOSPC or "No space left" in str(exc):
            raise GenerateError(f"disk full writing to {config.out}: {done} complete shards are "
                                "intact; free space and rerun the same command to resume") from None
        if isinstance(exc, ShardFailure):
            raise GenerateError(f"{exc}; {done} complete shards are intact, rerun the same "
                                "command to resume") from None
        raise
    write_manifest(config, command, "complete", gl_renderer=renderer, generating=bool(todo))
    write_dataset_scenes(config)
    return todo


def replay_source(config: GenerateConfig) -> dict | None:
    """The scene file a replay renders, ``{file, sha256}``; None for a simulated dataset."""
    if config.scenes is None:
        return None
    return {"file": config.scenes, "sha256": sha256_file(Path(config.scenes))}


def write_dataset_scenes(config: GenerateConfig) -> Path | None:
    """Write ``scenes.jsonl.gz`` at the top of a complete dataset from its shards' scene
    records (sim/dataset/scene_file.py); None, nothing written, when a shard was made before
    they were kept."""
    out = Path(config.out)
    lines: list[str] = []
    models: dict[str, str] = {}
    for k in range(config.num_shards):
        scenes = shard_scenes(out / shard_name(k))
        if scenes is None:
            return None
        lines += scenes[0]
        clash = [n for n, d in scenes[1].items() if models.setdefault(n, d) != d]
        if clash:
            raise GenerateError(f"{out}: complete, but its shards were made with two models of "
                                f"{clash[0]} (another version allowed on resume): no "
                                f"{FILE_NAME} written")
    header = {"config": config.data_config(), "config_hash": config.hash(),
              "frames": config.frames, "frames_per_shard": config.frames_per_shard,
              "cameras": {name: [K.fx, K.fy, K.cx, K.cy, K.width, K.height]
                          for name, K in config.cameras().items()},
              "models": dict(sorted(models.items()))}
    return write_scene_file(out / FILE_NAME, header, lines)


def _clean_temporaries(out: Path) -> None:
    """Remove temporaries of earlier, dead runs (never renamed: their writers are gone)."""
    for tmp in out.glob(".shard-*.tmp"):
        pid = int(tmp.name.split(".")[2])
        if not process_alive(pid):
            tmp.unlink(missing_ok=True)


def process_alive(pid: int) -> bool:
    """Whether a process runs (a zombie, killed but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


def _read_manifest(path: Path) -> dict | None:
    """An existing manifest's content, None when there is none (or it cannot be read)."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _git_revision() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent,
                              capture_output=True, text=True, timeout=5).stdout.strip() or \
            "unknown"
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"


def _jsonable(value):
    return json.loads(json.dumps(value))

