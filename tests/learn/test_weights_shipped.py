"""The files of weights/: each row of docs/results/table1.json that names one has its sha256,
stays under 5 MB, and scores under 20 degrees at low occlusion on scenes the test generates
(random rotations score 126.5). For an object with a declared symmetry (the clamp) the score is
the symmetry-aware error; a model whose own synthetic row is above 20 degrees there (the clamp
trained with the paper's plain loss, which cannot tell the two poses of the half turn apart:
docs/learning.md) must score under its row's figure plus 10 degrees instead."""

from __future__ import annotations

import json

import pytest

from eval.cli import main as eval_main
from eval.table1 import read_table
from learn.weights import MAX_BYTES, WEIGHTS_DIR, file_sha256, load_model_file
from tests.helpers import ROOT

ROWS = [r for r in read_table(ROOT / "docs/results/table1.json") if r.weights]
FILES = sorted({r.weights for r in ROWS})


def test_the_table_ships_weights_and_every_file_is_in_it():
    assert ROWS, "no row of docs/results/table1.json names a weights file"
    assert {str(p.relative_to(ROOT)) for p in WEIGHTS_DIR.glob("*.pt")} == set(FILES)


@pytest.mark.parametrize("row", ROWS, ids=lambda r: f"{r.weights}-{r.test}")
def test_each_row_names_its_file_by_sha256(row):
    path = ROOT / row.weights
    assert path.stat().st_size <= MAX_BYTES
    assert file_sha256(path) == row.sha256
    payload = load_model_file(path)
    assert payload["arch"] == row.method and payload["epochs"] == row.epochs
    assert payload["config"]["loss"] == row.loss
    assert payload["training_data"]["frames"] == row.train_frames


@pytest.fixture(scope="module")
def low_occlusion_scenes(tmp_path_factory):
    """Per object: 24 frames of few distractors (seed 7, neither training nor test seed)."""
    from tests.conftest import generate

    made = {}

    def scenes(obj: str):
        if obj not in made:
            out = tmp_path_factory.mktemp(obj) / "ds"
            assert generate(out, "--objects", obj, "--frames", "24", "--frames-per-shard", "12",
                            "--views-per-scene", "6", "--distractors", "1:2", "--seed", "7") == 0
            made[obj] = out
        return made[obj]
    return scenes


@pytest.mark.parametrize("path", FILES)
def test_each_file_scores_under_20_degrees_at_low_occlusion(path, low_occlusion_scenes,
                                                            tmp_path):
    obj = load_model_file(ROOT / path)["object"]["name"]
    short = {"035_power_drill": "drill", "011_banana": "banana",
             "052_extra_large_clamp": "clamp", "019_pitcher_base": "pitcher"}[obj]
    out = tmp_path / "report"
    assert eval_main(["--checkpoint", str(ROOT / path), "--data",
                      str(low_occlusion_scenes(short)), "--object", short, "--out",
                      str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    (method,) = metrics["methods"].values()
    error = "rot_err_sym_deg" if "rot_err_sym_deg" in method else "rot_err_deg"
    low = next(b for b in method[error]["paper_bins"] if b["label"] == "low")
    (row,) = [r for r in ROWS if r.weights == path and r.test == "synthetic"]
    own = row.low_sym if error == "rot_err_sym_deg" else row.low
    assert low["n"] >= 10 and low["mean"] < (own + 10.0 if own > 20.0 else 20.0)
