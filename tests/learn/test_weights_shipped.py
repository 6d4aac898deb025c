"""The files of weights/: every synthetic row of docs/results/table1.json names one, by its
sha256; each stays under 5 MB, holds float16 weights of the row's object without optimiser
state, and run as ``eval-run --pretrained ARCH:OBJECT[-VARIANT] --data DIR`` (the object and
the report's folder by default) scores under 20 degrees at low occlusion on scenes the test
generates with the depth of the row's training (random rotations score 126.5). For an object
with a declared symmetry (the clamp) the score is the symmetry-aware error; a model whose own
synthetic row is above 20 degrees there (the clamp trained with the paper's plain loss, which
cannot tell the two poses of the half turn apart: docs/results.md) must score under its row's
figure plus 10 degrees instead."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from eval.cli import main as eval_main
from eval.table1 import CLEAN, CLEAN_DEPTH, judged, read_table
from learn.checkpoint import read_torch_file
from learn.config import TrainConfig
from learn.predict import Predictor
from learn.weights import (
    FORMAT,
    MAX_BYTES,
    WEIGHTS_DIR,
    file_sha256,
    is_statistic,
    load_model_file,
    pretrained_name,
)
from sim.assets import load_catalog
from tests.helpers import ROOT

TABLE = read_table(ROOT / "docs/results/table1.json")
ROWS = [r for r in TABLE if r.weights]
FILES = sorted({r.weights for r in ROWS})
BEFORE = ROOT / "tests/data/before_nested_config"  # written by older code (its README)
RECORDED = dict(np.load(BEFORE / "predictions.npz"))
#: the files of the rows of clean depth, all written before the nested config (those trained
#: on a depth model came after it)
PINNED = sorted({r.weights for r in ROWS if r.training == CLEAN})


def test_the_readme_comparison_is_the_tables_own_and_moves_no_figure_by_half_a_degree():
    """weights/README.md's float32 / float16 section is what scripts/table1_rows.py draws from
    the table, and the float16 file of every row is within 0.5 degrees of its checkpoint."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    from table1_rows import precision_table

    readme = (WEIGHTS_DIR / "README.md").read_text()
    section = readme.split("<!-- precision:begin -->\n")[1].split("\n<!-- precision:end -->")[0]
    assert section == precision_table(TABLE)
    assert len(section.splitlines()) == 2 + len(ROWS)
    for r in ROWS:
        low, moderate = judged(r)
        assert abs(r.fp16_low - low) < 0.5 and abs(r.fp16_moderate - moderate) < 0.5, r.weights


def test_every_synthetic_row_ships_its_file_and_every_file_is_in_the_table():
    assert ROWS, "no row of docs/results/table1.json names a weights file"
    unshipped = [(r.method, r.object, r.loss) for r in TABLE
                 if r.test == "synthetic" and not r.weights]
    assert not unshipped, f"synthetic rows without weights: {unshipped}"
    assert {str(p.relative_to(ROOT)) for p in WEIGHTS_DIR.glob("*.pt")} == set(FILES)
    assert {Path(p).stem for p in PINNED} <= RECORDED.keys()


@pytest.mark.parametrize("row", ROWS, ids=lambda r: f"{r.weights}-{r.test}")
def test_each_row_names_its_file_by_sha256(row):
    path = ROOT / row.weights
    assert path.stat().st_size <= MAX_BYTES
    assert file_sha256(path) == row.sha256
    raw = read_torch_file(path)
    assert raw["format"] == FORMAT and not {"optimizer", "scheduler"} & raw.keys()
    learned = {k: v.dtype for k, v in raw["model"].items()
               if v.is_floating_point() and not is_statistic(k)}
    assert learned and set(learned.values()) == {torch.float16}
    payload = load_model_file(path)
    assert payload["arch"] == row.method and payload["epochs"] == row.epochs
    assert payload["config"]["loss"] == row.loss and payload["config"]["points"] == 256
    assert payload["training_data"]["frames"] == row.train_frames
    assert payload["object"]["name"] == load_catalog().resolve(row.object)


@pytest.fixture(scope="module")
def low_occlusion_scenes(tmp_path_factory):
    """Per object and depth (a row's ``depth``): 24 frames of few distractors (seed 7, neither
    training nor test seed), of that --depth-noise model unless clean."""
    from tests.conftest import generate

    made = {}

    def scenes(obj: str, depth: str):
        if (obj, depth) not in made:
            noise = [] if depth == CLEAN_DEPTH else ["--depth-noise", depth]
            out = tmp_path_factory.mktemp(obj) / "ds"
            assert generate(out, "--objects", obj, "--frames", "24", "--frames-per-shard", "12",
                            "--views-per-scene", "6", "--distractors", "1:2", "--seed", "7",
                            *noise) == 0
            made[obj, depth] = out
        return made[obj, depth]
    return scenes


#: registration.json of the drill scan the scan-trained file was trained on
#: (studies/14_real_drill/sensor_models.sh)
SCAN_REGISTRATION = ROOT / "tests/data/registrations/035_power_drill.json"

#: the files the default run scores on fresh scenes: one PN and one DG, and the symmetric clamp
#: (the symmetry-aware branch); the slow run scores every file. The predictions of every file
#: of PINNED are pinned by the last test either way.
SCORED_BY_DEFAULT = {"weights/pn_drill.pt", "weights/dg_drill.pt", "weights/pn_clamp_sym.pt"}


@pytest.mark.parametrize("path", [p if p in SCORED_BY_DEFAULT else
                                  pytest.param(p, marks=pytest.mark.slow) for p in FILES])
def test_each_file_scores_under_20_degrees_at_low_occlusion(path, low_occlusion_scenes,
                                                            tmp_path, monkeypatch):
    (row,) = [r for r in ROWS if r.weights == path and r.test == "synthetic"]
    name = pretrained_name(Path(path).stem)  # pn_clamp_sym -> pn:clamp-sym
    monkeypatch.chdir(tmp_path)
    scenes = low_occlusion_scenes(row.object, row.depth)
    # a model of the registered scan is scored on the built-in's scenes through the registration
    # it was trained with (the same frame, another surface)
    registration = ["--registration", str(SCAN_REGISTRATION)] if "scan" in row.training else []
    assert eval_main(["--pretrained", name, "--data", str(scenes), *registration]) == 0
    metrics = json.loads((tmp_path / "reports/ds/metrics.json").read_text())
    (method,) = metrics["methods"].values()
    error = "rot_err_sym_deg" if "rot_err_sym_deg" in method else "rot_err_deg"
    low = next(b for b in method[error]["paper_bins"] if b["label"] == "low")
    own = row.low_sym if error == "rot_err_sym_deg" else row.low
    assert low["n"] >= 10 and low["mean"] < (own + 10.0 if own > 20.0 else 20.0)


@pytest.mark.parametrize("path", [*PINNED, "tests/data/before_nested_config/dg_drill_tiny_last.pt"])
def test_each_file_predicts_what_it_predicted_before_the_config_was_nested(path):
    """Each weights file of PINNED, and a learn-train checkpoint with its optimiser state,
    written by the code before the nested TrainConfig and the split of the networks' module,
    loads with its recorded config hash and gives the rotations that code gave on the same
    segments."""
    ckpt = read_torch_file(ROOT / path)
    assert TrainConfig.from_dict(ckpt["config"]).hash() == ckpt["config_hash"]
    segments = list(RECORDED["segments"])
    R = Predictor.load(ROOT / path).predict(segments, seed=0)
    np.testing.assert_allclose(R, RECORDED[Path(path).stem], atol=1e-5, rtol=0)
