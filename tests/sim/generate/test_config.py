"""String modes are Literal types checked where the configuration is built: a typo is an
error naming the flag, and an option object is built by keyword."""

from __future__ import annotations

import pytest

from learn.data import DataError, SegmentOptions
from sim.control.request import RESTING_FIRST, OcclusionRequest
from sim.core.errors import ConfigError
from sim.generate.config import GenerateConfig


def test_segment_options_are_keyword_only_and_checked():
    with pytest.raises(TypeError):
        SegmentOptions(256, "gt")  # positional: refused
    with pytest.raises(DataError, match=r"^--translation: expected gt or centroid, got centriod$"):
        SegmentOptions(translation="centriod")
    assert SegmentOptions(translation="centroid").translation == "centroid"


@pytest.mark.parametrize("field, flag, expected", [
    ("occluder", "--occluder", "auto, resting or floating"),
    ("occlusion_variant", "--occlusion-variant", "inframe or trunc"),
    ("shading", "--shading", "flat or realistic"),
    ("support", "--support", "random, table or bin"),
    ("placement", "--placement", "drop or upright"),
    ("backend", "--backend", "local or ray"),
])
def test_generate_modes_name_the_flag(field, flag, expected):
    with pytest.raises(ConfigError) as err:
        GenerateConfig(**{field: "typo"})
    assert str(err.value) == f"{flag}: expected {expected}, got typo"


def test_occlusion_request_checks_its_modes_and_band():
    with pytest.raises(ConfigError, match="^--occluder: expected auto, resting or floating"):
        OcclusionRequest(0.2, 0.3, 0.25, occluder_mode="rest")
    with pytest.raises(ConfigError, match="^--occlusion-variant: expected inframe or trunc"):
        OcclusionRequest(0.2, 0.3, 0.25, variant="truncated")
    with pytest.raises(ConfigError, match="^--occlusion: expected 0 <= LO <= level <= HI <= 1"):
        OcclusionRequest(0.3, 0.2, 0.25)


def test_placements_per_mode():
    auto = OcclusionRequest(0.2, 0.3, 0.25)
    assert [auto.placements(a) for a in (1, RESTING_FIRST, RESTING_FIRST + 1)] == [
        ("resting",), ("resting",), ("resting", "floating")]
    for mode in ("resting", "floating"):
        request = OcclusionRequest(0.2, 0.3, 0.25, occluder_mode=mode)
        assert request.placements(1) == request.placements(99) == (mode,)


def test_assets_are_recorded_absolute_so_readers_find_them_from_anywhere(tmp_path,
                                                                        monkeypatch):
    monkeypatch.chdir(tmp_path)
    config = GenerateConfig(assets="models")
    assert config.assets == str((tmp_path / "models").resolve())
    assert config.data_config()["assets"] == config.assets
    assert GenerateConfig().assets is None


def test_depth_noise_is_a_named_model_and_old_datasets_keep_their_hash():
    """Hashes of datasets made when --depth-noise was a switch (false and true)."""
    old = {GenerateConfig(): "d6a83665763dc819",
           GenerateConfig(depth_noise=True): "d2761432d3a421e9",
           GenerateConfig(objects=("011_banana",), seed=3, depth_noise=True,
                          shading="realistic"): "ab40ca0d78299f65"}
    for config, pinned in old.items():
        assert config.hash() == pinned
    assert GenerateConfig(depth_noise=True).depth_noise == "edge-dropout"
    assert GenerateConfig(depth_noise=False).depth_noise == "none"
    assert GenerateConfig(depth_noise="edge-dropout").hash() == "d2761432d3a421e9"
    assert GenerateConfig(depth_noise="edge-dropout").data_config()["depth_noise"] is True
    assert GenerateConfig().data_config()["depth_noise"] is False
    sl = GenerateConfig(depth_noise="structured-light")
    assert sl.data_config()["depth_noise"] == "structured-light"
    assert sl.hash() not in old.values()
    assert GenerateConfig(**sl.data_config()) == sl  # a manifest's config reads back
    with pytest.raises(ConfigError, match="^--depth-noise: expected none, edge-dropout or "
                                          "structured-light, got kinect$"):
        GenerateConfig(depth_noise="kinect")


def test_placement_is_recorded_and_the_default_keeps_old_hashes():
    """``drop``, the only placement before --placement, is left out of the data config, so
    datasets made before it keep their hash; ``upright`` is recorded and hashed."""
    assert GenerateConfig(placement="drop").hash() == GenerateConfig().hash() == \
        "d6a83665763dc819"
    assert "placement" not in GenerateConfig().data_config()
    upright = GenerateConfig(placement="upright")
    assert upright.data_config()["placement"] == "upright"
    assert upright.hash() == "7706885ad2976871"
    assert GenerateConfig(**upright.data_config()) == upright  # a manifest's config reads back
