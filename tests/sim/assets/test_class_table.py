"""One class table (sim/assets/class_table.py): models loaded with --assets never share a class id
with the built-ins or with each other; a model of a YCB-Video object replaces that built-in."""

import shutil

import pytest

from sim.assets import load_catalog
from sim.assets.class_table import CLASS_NAMES
from sim.formats.bop_writer import write_models

OBJECTS = ("035_power_drill", "011_banana", "052_extra_large_clamp")


@pytest.fixture(scope="module")
def bop_models(tmp_path_factory):
    """Three built-ins exported as a BOP models folder by our writer (with class_names.json)."""
    root = tmp_path_factory.mktemp("bop_models")
    catalog = load_catalog()
    write_models(root / "export" / "models", [catalog.get(n) for n in OBJECTS])
    return root


@pytest.fixture(autouse=True)
def vhacd_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("ROTSIM_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


def one_to_one(catalog) -> dict[int, str]:
    table = catalog.class_table()
    assert len(table) == len(catalog.names) == len(set(table.values()))
    assert {catalog.get(n).class_id for n in catalog.names} == set(table)
    return table


def test_our_export_replaces_the_built_ins_it_holds(bop_models):
    assert (bop_models / "export" / "models" / CLASS_NAMES).exists()
    catalog = load_catalog(bop_models / "export" / "models")
    table = one_to_one(catalog)
    assert len(table) == 21
    assert table[15] == "obj_000015" and table[10] == "obj_000010" and table[20] == "obj_000020"
    assert "035_power_drill" not in catalog.names
    for name in ("drill", "035_power_drill", "obj_000015"):
        assert catalog.resolve(name) == "obj_000015"
    assert catalog.source("obj_000015").endswith("models")
    assert catalog.alias("obj_000015") == "drill, 035_power_drill"
    assert table[1] == "002_master_chef_can"  # the others stay built-in


def test_an_unknown_bop_dataset_gets_fresh_ids(bop_models, tmp_path):
    other = tmp_path / "tless" / "models"
    shutil.copytree(bop_models / "export" / "models", other)
    (other / "class_names.json").unlink()
    catalog = load_catalog(other)
    table = one_to_one(catalog)
    assert len(table) == 24
    assert [table[i] for i in (22, 23, 24)] == ["obj_000010", "obj_000015", "obj_000020"]
    assert table[15] == "035_power_drill" and catalog.resolve("drill") == "035_power_drill"


def test_bops_ycbv_release_is_numbered_as_ycb_video(bop_models, tmp_path):
    ycbv = tmp_path / "ycbv" / "models"
    shutil.copytree(bop_models / "export" / "models", ycbv)
    (ycbv / "class_names.json").unlink()
    table = one_to_one(load_catalog(ycbv))
    assert len(table) == 21 and table[15] == "obj_000015"


def test_ycb_video_scans_replace_their_built_ins(ycb_sample):
    with pytest.warns(UserWarning):  # the sample scans are in frames of their own
        catalog = load_catalog(ycb_sample)
    table = one_to_one(catalog)
    assert len(table) == 21
    assert table[15] == "035_power_drill" and catalog.source("035_power_drill") != "builtin"
