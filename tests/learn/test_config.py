"""learn/config.py: the groups of a run's settings, validated where they are made, the flat dict
checkpoints store, and its hash: the same for every shipped weights file as the file records
(and for new settings the values the flat TrainConfig gave before the groups existed)."""

from __future__ import annotations

from dataclasses import FrozenInstanceError, fields
from pathlib import Path

import pytest
import torch

from learn.checkpoint import read_torch_file
from learn.config import (
    GROUPS,
    LATER_DEFAULTS,
    RESUMABLE,
    SETTINGS,
    DataConfig,
    ModelConfig,
    OptimiserConfig,
    TrainConfig,
)
from learn.fused import FusedLayer
from learn.weights import WEIGHTS_DIR
from sim.core.errors import ConfigError

WEIGHTS = sorted(WEIGHTS_DIR.glob("*.pt"))


@pytest.mark.parametrize("path", WEIGHTS, ids=lambda p: p.name)
def test_each_weights_file_keeps_the_config_hash_it_records(path: Path):
    raw = read_torch_file(path)
    config = TrainConfig.from_dict(raw["config"])
    assert config.hash() == raw["config_hash"]
    flat = config.to_dict()
    assert {k: flat[k] for k in raw["config"]} == raw["config"]  # the file's own values
    assert set(flat) - set(raw["config"]) <= set(LATER_DEFAULTS)  # the settings it predates
    again = TrainConfig.from_dict(flat)
    assert again == config and again.hash() == config.hash()


def test_the_weights_folder_is_not_empty():
    assert len(WEIGHTS) >= 10


#: hashes the flat TrainConfig gave (learn/train.py before the groups), for settings the
#: shipped files do not all have: added later, or off the recipe's defaults
HASHES = {
    "defaults": ({}, "0ace2512291698ce"),  # weights/pn_drill.pt's
    "paper": ({"recipe": "paper"}, "c521c9323f2067c6"),
    "more data": ({"more_data": ["data/drill_more"]}, "7e320c8db11835e7"),
    "dg options": ({"arch": "dg", "pool": "max+avg", "dgcnn": "tensorflow",
                    "precision": "bf16"}, "2b0ad5269563997f"),
    "ycbv augmented": ({"data": None, "ycbv": "YCB_Video_Dataset", "with_syn": True,
                        "mask_px": 3, "bleed": 0.1, "centroid_sigma": 0.01,
                        "occlusion": (0.0, 0.5), "seed": 3}, "c867f9f6012e8b85"),
}


@pytest.mark.parametrize("name", HASHES)
def test_the_hash_is_the_flat_configs(name):
    settings, expected = HASHES[name]
    settings = {"object": "drill", "out": "runs/x", "data": "data/drill_train", **settings}
    config = TrainConfig.for_recipe(settings.pop("recipe", "stable"), **settings)
    assert config.hash() == expected
    again = TrainConfig.from_dict(config.to_dict())
    assert again == config and again.hash() == expected


def test_settings_go_to_their_groups_and_round_trip():
    config = TrainConfig.of(object="drill", out="runs/a", data="d", arch="dg", lr=0.003,
                            mask_px=2, workers=0, seed=5, occlusion=[0, 0.5])
    assert (config.data.object, config.data.occlusion, config.model.arch, config.optimiser.lr,
            config.augment.mask_px, config.runtime.workers, config.seed) == \
        ("drill", (0.0, 0.5), "dg", 0.003, 2, 0, 5)
    flat = config.to_dict()
    names = [f.name for group in GROUPS.values() for f in fields(group)] + ["seed"]
    assert sorted(flat) == sorted(names) and len(names) == len(SETTINGS) == 36
    assert set(RESUMABLE) <= set(flat) and set(LATER_DEFAULTS) <= set(flat)
    assert TrainConfig.from_dict(flat) == config
    assert TrainConfig.from_dict(flat).hash() == config.hash()
    with pytest.raises(TypeError, match="no setting colour"):
        TrainConfig.of(object="drill", out="o", colour="red")


def test_train_config_is_frozen_validated_and_hashed():
    config = TrainConfig.of(object="drill", out="runs/a")
    with pytest.raises(FrozenInstanceError):
        config.optimiser.lr = 0.1
    with pytest.raises(FrozenInstanceError):
        config.model = ModelConfig()
    for field, value, flag in [("arch", "pm", "--arch"), ("rotation_output", "6D",
                                                          "--rotation-output"),
                               ("schedule", "cosin", "--schedule"), ("loss", "geo", "--loss"),
                               ("translation", "GT", "--translation"), ("device", "gpu",
                                                                        "--device"),
                               ("epochs", 0, "--epochs"), ("lr", -1.0, "--lr"),
                               ("clip_grad", -1.0, "--clip-grad"),
                               ("occlusion", (0.5, 0.2), "--occlusion"),
                               ("mask_px", -1, "--mask-px"), ("workers", -1, "--workers"),
                               ("width", 0.0, "--width"), ("val_fraction", 1.0,
                                                           "--val-fraction")]:
        with pytest.raises(ConfigError, match=f"^{flag}: expected"):
            TrainConfig.of(object="drill", out="runs/a", **{field: value})
    with pytest.raises(ConfigError, match="^--recipe: expected stable or paper, got papr"):
        TrainConfig.for_recipe("papr")
    paper = TrainConfig.for_recipe("paper", object="drill", out="o", lr=None)
    assert (paper.optimiser.lr, paper.optimiser.batch_size, paper.optimiser.schedule,
            paper.optimiser.clip_grad, paper.model.rotation_output) == \
        (0.008, 128, "constant", 0.0, "axis_angle")
    assert TrainConfig.for_recipe("paper", object="drill", out="o", lr=0.001).optimiser.lr \
        == 0.001
    # the hash leaves out what may change on resume, and nothing else
    h = config.hash()
    assert TrainConfig.of(object="drill", out="runs/b", epochs=3, workers=4).hash() == h
    assert TrainConfig.of(object="drill", out="runs/a", lr=0.003).hash() != h
    assert TrainConfig.of(object="drill", out="runs/a", recipe="paper").hash() != h
    assert TrainConfig.from_dict(config.to_dict()) == config
    # a checkpoint from before recipes: the paper's settings it was trained with
    old = {k: v for k, v in config.to_dict().items()
           if k not in ("recipe", "schedule", "warmup_epochs", "clip_grad")}
    old.update(lr=0.008, rotation_output="axis_angle")
    restored = TrainConfig.from_dict(old).optimiser
    assert (restored.recipe, restored.schedule, restored.clip_grad) == ("paper", "constant", 0)


def test_a_resumed_run_may_change_only_the_resumable_settings():
    config = TrainConfig.of(object="drill", out="runs/a", data="d")
    saved = {k: v for k, v in config.to_dict().items() if k not in LATER_DEFAULTS}
    assert config.changed_since(saved) == []  # a run from before the later settings
    assert config.changed_since({**saved, "epochs": 9, "out": "x", "device": "cpu"}) == []
    assert config.changed_since({**saved, "lr": 0.1, "pool": "max+avg"}) == ["lr", "pool"]


@pytest.mark.parametrize("field, default, other, bad", [
    ("pool", "max", "max+avg", "mean"), ("dgcnn", "pytorch", "tensorflow", "keras")])
def test_a_dg_option_is_for_dg_and_changes_the_hash_only_when_given(field, default, other, bad):
    def config(arch="dg", **kw):
        return TrainConfig.of(object="drill", out="o", data="d", arch=arch, **kw)

    assert config(**{field: default}).hash() == config().hash()
    assert config(**{field: other}).hash() != config().hash()
    flag = f"--{field} {other}".replace("+", "\\+")
    with pytest.raises(ConfigError, match=f"{flag}: for --arch dg only"):
        config("pn", **{field: other})
    with pytest.raises(ConfigError, match=f"--{field}"):
        config(**{field: bad})


def test_the_model_config_builds_the_network_it_names():
    torch.manual_seed(0)
    model = ModelConfig(arch="dg", dgcnn="tensorflow", width=0.25, k=6, precision="bf16",
                        rotation_output="axis_angle").build()
    assert [e.centre.out_features for e in model.edges] == [16, 16, 16, 32]
    assert model.output == "axis_angle" and all(e.k == 6 for e in model.edges)
    layers = [m for m in model.modules() if isinstance(m, FusedLayer)]
    assert layers and all(m.fused and m.dtype == torch.bfloat16 for m in layers)
    assert DataConfig("drill").points == 256 and OptimiserConfig().recipe == "stable"
