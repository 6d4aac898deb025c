"""The generator's shared flags (sim/cli/common.py): every option unset is None (so the config
file's value stands), and sim-generate and sim-sweep parse the same flags."""

import argparse

from sim.cli.common import add_generate_flags, generate_options
from sim.generate.config import GenerateConfig, build_config


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser()
    add_generate_flags(p)
    return p


def test_unset_flags_are_none_and_leave_the_file_alone():
    options = generate_options(parser().parse_args([]))
    assert set(options) <= {f.name for f in GenerateConfig.__dataclass_fields__.values()}
    assert all(v is None for v in options.values())
    config = build_config({"objects": "banana", "seed": 7}, options)
    assert (config.objects, config.seed) == (("banana",), 7)


def test_flags_win_over_the_file():
    args = parser().parse_args(["--objects", "drill,clamp", "--seed", "3", "--depth-noise",
                                "--occlusion", "0.2:0.4", "--distractors", "1:2",
                                "--placement", "upright"])
    config = build_config({"objects": "banana", "seed": 7}, generate_options(args))
    assert config.objects == ("drill", "clamp") and config.seed == 3
    assert config.depth_noise == "structured-light"  # the flag alone
    assert config.occlusion == (0.2, 0.4) and config.distractors == (1, 2)
    assert config.placement == "upright"


def test_depth_noise_takes_a_model_name():
    for flags, model in ((["--depth-noise", "edge-dropout"], "edge-dropout"),
                         (["--depth-noise", "none"], "none"), ([], "none")):
        options = generate_options(parser().parse_args(flags))
        assert build_config({}, options).depth_noise == model
    assert build_config({"depth_noise": True}, {}).depth_noise == "edge-dropout"  # old files
