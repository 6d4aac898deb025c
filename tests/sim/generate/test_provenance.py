"""Versions checked on resume (sim/generate/provenance.py, sim/generate/driver.py
check_versions): a dataset made with other versions of the packages that change the data,
another GL renderer or other depth sensor parameters, is not extended without
--allow-version-change, and nothing already written is touched."""

from __future__ import annotations

import json
import shutil
from importlib import metadata
from pathlib import Path

import pytest

from sim.generate.provenance import (
    DATA_PACKAGES,
    VersionChange,
    installed_versions,
    parameter_changes,
    probe_gl_renderer,
    version_changes,
)
from tests.conftest import generate


def test_installed_versions_are_the_metadata_and_none_when_absent():
    versions = installed_versions((*DATA_PACKAGES, "no-such-package-rotsim"))
    assert versions["manifold3d"] == metadata.version("manifold3d")
    assert versions["numpy"] == metadata.version("numpy")
    assert versions["no-such-package-rotsim"] is None


def test_version_changes_name_both_versions_and_skip_unrecorded_keys():
    recorded = {"manifold3d": "3.5.5", "numpy": "2.4.6"}
    installed = {"manifold3d": "4.0.0", "numpy": "2.4.6", "scipy": "1.17.1"}
    assert version_changes(recorded, installed) == [VersionChange("manifold3d", "3.5.5",
                                                                  "4.0.0")]
    assert VersionChange("manifold3d", "3.5.5", "4.0.0").describe() == \
        "manifold3d 3.5.5 (now 4.0.0)"
    assert version_changes(recorded, {"manifold3d": None})[0].describe() == \
        "manifold3d 3.5.5 (now absent)"


def test_parameter_changes_name_each_parameter_and_the_ones_added_since():
    recorded = {"name": "structured-light", "params": {"edge_px": 3, "outline_px": 3}}
    now = {"name": "structured-light", "params": {"version": 2, "edge_px": 1, "outline_px": 3}}
    assert [c.describe() for c in parameter_changes(recorded, now)] == [
        "structured-light edge_px 3 (now 1)", "structured-light version absent (now 2)"]
    assert parameter_changes(now, now) == []


def test_probed_renderer_is_the_one_the_workers_record(reference):
    manifest = json.loads((reference / "manifest.json").read_text())
    assert probe_gl_renderer() == manifest["gl_renderer"]


def _files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}


def _record(out: Path, **changes) -> None:
    path = out / "manifest.json"
    manifest = json.loads(path.read_text())
    for key, value in changes.items():
        if key in ("gl_renderer", "depth_noise_model"):
            manifest[key] = value
        else:
            manifest["versions"][key] = value
    path.write_text(json.dumps(manifest, indent=1))


@pytest.mark.parametrize("change, named", [
    ({"manifold3d": "3.0.0"}, f"manifold3d 3.0.0 (now {metadata.version('manifold3d')})"),
    ({"gl_renderer": "softpipe"}, "gl_renderer softpipe (now "),
    ({"depth_noise_model": {"name": "none", "params": {"version": 0}}},
     "none version 0 (now absent)"),
])
def test_resume_with_other_versions_is_refused_and_touches_nothing(reference, tmp_path, capsys,
                                                                   change, named):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    _record(out, **change)
    before = _files(out)
    assert generate(out, "--frames", "9") == 2  # one more shard wanted
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err and "--allow-version-change" in err
    assert _files(out) == before


def test_allowed_version_change_goes_on_and_is_recorded(reference, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    _record(out, manifold3d="3.0.0")
    assert generate(out, "--frames", "9", "--allow-version-change") == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete" and len(manifest["shards"]) == 3
    assert manifest["versions"]["manifold3d"] == metadata.version("manifold3d")
    (allowed,) = manifest["allowed_version_changes"]
    assert allowed["frames_before"] == 6
    assert allowed["changes"] == [{"package": "manifold3d", "recorded": "3.0.0",
                                   "installed": metadata.version("manifold3d")}]
    # a later resume with these versions is not a change, and the record stays
    assert generate(out, "--frames", "9") == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["allowed_version_changes"]) == 1


def test_allowed_renderer_change_is_the_datasets_renderer_from_then_on(reference, tmp_path,
                                                                      capsys):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    _record(out, gl_renderer="softpipe")
    assert generate(out, "--frames", "9", "--allow-version-change") == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["gl_renderer"] == probe_gl_renderer() != "softpipe"
    assert generate(out, "--frames", "12") == 0, capsys.readouterr().err
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["shards"]) == 4 and len(manifest["allowed_version_changes"]) == 1


def test_complete_dataset_rerun_is_not_refused_and_keeps_the_record(reference, tmp_path,
                                                                   capsys):
    """Nothing to generate, nothing mixed: a rerun of a complete dataset is not a resume, and
    it leaves the recorded versions as they were, so a later resume is still refused."""
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    older_model = {"name": "none", "params": {"version": 0}}
    _record(out, numpy="1.0.0", depth_noise_model=older_model)
    assert generate(out) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert len(manifest["shards"]) == 2 and manifest["versions"]["numpy"] == "1.0.0"
    assert manifest["depth_noise_model"] == older_model
    capsys.readouterr()
    assert generate(out, "--frames", "9") == 2
    err = capsys.readouterr().err
    assert "numpy 1.0.0 (now " in err and "none version 0 (now absent)" in err
