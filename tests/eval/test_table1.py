"""docs/results/table1.json: rows from eval-run reports, replaced by key, rendered with goals."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import replace

import pytest

from eval.cli import main as eval_main
from eval.table1 import (
    Table1Error,
    Table1Row,
    dataset_digest,
    goal,
    main,
    markdown,
    mixed_test_sets,
    read_table,
    row_from_report,
    upsert,
    write_table,
)

CHECKPOINT = {"config": {"arch": "dg", "loss": "geodesic"}, "history": [{}] * 15}


def metrics(name: str = "035_power_drill", low: float = 2.25, moderate: float = 3.0,
            sym: tuple[float, float] | None = None) -> dict:
    bins = [{"label": "moderate", "n": 140, "mean": moderate},  # read by label, not position
            {"label": "low", "n": 900, "mean": low}]
    fine = [{"label": "0.2-0.3", "n": 30, "mean": 2.0}, {"label": "0.3-0.4", "n": 10, "mean": 6.0},
            {"label": "0.4-0.5", "n": 0, "mean": math.nan},
            {"label": "0.5-0.6", "n": 100, "mean": 40.0}]
    method = {"rot_err_deg": {"paper_bins": bins, "fine_bins": fine}}
    if sym is not None:  # an object with a declared symmetry: eval-run adds the aware error
        method["rot_err_sym_deg"] = {"paper_bins": [{"label": "low", "n": 900, "mean": sym[0]},
                                                    {"label": "moderate", "n": 140,
                                                     "mean": sym[1]}],
                                     "fine_bins": [dict(b, mean=b["mean"] / 2) for b in fine]}
    return {"object": {"name": name}, "methods": {"dg_drill": method}}


def row(checkpoint: dict = CHECKPOINT, **kw) -> Table1Row:
    return row_from_report(metrics(**kw), "dg_drill", checkpoint, 20000, "synthetic", "cmd")


def test_a_row_takes_the_paper_bins_by_label_and_the_training_from_the_checkpoint():
    r = row()
    assert (r.method, r.object, r.test, r.loss) == ("dg", "drill", "synthetic", "geodesic")
    assert (r.low, r.moderate, r.n_low, r.n_moderate) == (2.25, 3.0, 900, 140)
    # 0.2 <= O < 0.5: (30 x 2 + 10 x 6) / 40, the empty bin and O >= 0.5 left out
    assert (r.moderate_under_half, r.n_moderate_under_half) == (3.0, 40)
    assert (r.epochs, r.train_frames, r.command) == (15, 20000, "cmd")
    assert row_from_report(metrics("019_pitcher_base"), "dg_drill", CHECKPOINT, 1, "real-scan",
                           "c").object == "pitcher"
    assert math.isnan(r.low_sym) and math.isnan(r.moderate_sym)  # the drill declares none


def test_the_moderate_mean_under_half_leaves_the_misses_out_of_the_mean():
    # 0.2-0.3: 30 cases of which 10 without a pose, mean 2 over the other 20; 0.3-0.4: 10, mean 6
    m = metrics()
    m["methods"]["dg_drill"]["rot_err_deg"]["fine_bins"][0]["no_output"] = 10
    r = row_from_report(m, "dg_drill", CHECKPOINT, 20000, "synthetic", "cmd")
    assert r.n_moderate_under_half == 40 and r.moderate_under_half == pytest.approx(100 / 30)


def test_a_symmetric_object_has_aware_means_and_the_symmetric_loss_is_judged_on_them():
    # the paper's DG+gt clamp row is 34.1 / 68.2 (docs/design.md)
    plain = row(name="052_extra_large_clamp", low=80.0, moderate=90.0, sym=(3.0, 9.0))
    assert (plain.object, plain.low_sym, plain.moderate_sym) == ("clamp", 3.0, 9.0)
    assert goal(plain) == "not met (low, moderate)"  # the paper's loss: the plain error
    assert plain.moderate_under_half == 3.0  # of the plain error, (30 x 2 + 10 x 6) / 40
    symmetric = {"config": {"arch": "dg", "loss": "symmetric"}, "history": [{}] * 15}
    aware = row(symmetric, name="052_extra_large_clamp", low=80.0, moderate=90.0, sym=(3.0, 9.0))
    assert aware.loss == "symmetric" and goal(aware) == "met"
    assert aware.moderate_under_half == 1.5  # of the symmetry-aware error (halved fine bins)
    assert goal(row(symmetric, name="052_extra_large_clamp", sym=(40.0, 9.0))) == "not met (low)"
    line = markdown([aware]).splitlines()[2]
    assert line.startswith("| clamp | DG | symmetric | synthetic | 80.0 / 90.0 | 3.0 / 9.0 |")
    assert Table1Row.from_json(aware.to_json()) == aware


def test_bad_reports_are_refused_by_what_is_wrong():
    with pytest.raises(Table1Error, match="003_cracker_box"):
        row(name="003_cracker_box")
    with pytest.raises(Table1Error, match="--method 'pn'.*dg_drill"):
        row_from_report(metrics(), "pn", CHECKPOINT, 1, "synthetic", "c")
    with pytest.raises(Table1Error, match="--test 'real'"):
        row_from_report(metrics(), "dg_drill", CHECKPOINT, 1, "real", "c")


def test_goal_is_at_or_under_the_paper_row_of_object_and_method():
    # the paper's DG+gt drill row is 4.3 / 2.6 (docs/design.md)
    assert goal(row(low=4.3, moderate=2.6)) == "met"
    assert goal(row(low=4.31, moderate=2.6)) == "not met (low)"
    assert goal(row(low=1.0, moderate=9.0)) == "not met (moderate)"
    assert goal(row(low=math.nan, moderate=1.0)) == "not met (low)"  # an empty bin
    assert goal(row(name="019_pitcher_base")) == "no paper row"


def test_upsert_replaces_by_key_and_orders_like_the_paper(tmp_path):
    drill, banana = row(), row(name="011_banana")
    rows = upsert(upsert([], drill), banana)
    assert [r.object for r in rows] == ["banana", "drill"]
    newer = row(low=1.5)
    rows = upsert(rows, newer)
    assert len(rows) == 2 and rows[1].low == 1.5
    path = tmp_path / "results" / "table1.json"
    write_table(path, rows + [row(name="019_pitcher_base", moderate=math.nan)])
    doc = json.loads(path.read_text())
    assert doc["rows"][2]["moderate"] is None and doc["rows"][1]["low"] == 1.5
    assert read_table(path)[:2] == rows and math.isnan(read_table(path)[2].moderate)


def test_float16_figures_and_the_test_digest_go_through_the_file_and_default_to_empty(tmp_path):
    shipped = replace(row(), weights="weights/dg_drill.pt", sha256="ab" * 32,
                      fp16_low=2.2504, fp16_moderate=math.nan, test_digest="0123456789abcdef")
    path = tmp_path / "table1.json"
    write_table(path, [shipped])
    (stored,) = json.loads(path.read_text())["rows"]
    assert (stored["fp16_low"], stored["fp16_moderate"]) == (2.25, None)  # 3 decimals, NaN null
    (back,) = read_table(path)
    assert back.fp16_low == 2.25 and math.isnan(back.fp16_moderate)
    assert back.test_digest == "0123456789abcdef" and back.weights == "weights/dg_drill.pt"
    for name in ("fp16_low", "fp16_moderate", "test_digest", "weights"):
        del stored[name]  # a row written before these fields existed
    path.write_text(json.dumps({"schema": "rotsim.table1/1", "rows": [stored]}))
    (old,) = read_table(path)
    assert math.isnan(old.fp16_low) and math.isnan(old.fp16_moderate)
    assert old.test_digest is None and old.weights is None


def test_the_dataset_digest_is_the_sha256_of_the_shard_list():
    shards = [{"name": "shard-00000.h5", "sha256": "aa"}, {"name": "shard-00001.h5",
                                                          "sha256": "bb"}]
    by_hand = hashlib.sha256(b"shard-00000.h5 aa\nshard-00001.h5 bb").hexdigest()[:16]
    assert dataset_digest({"shards": shards}) == by_hand
    assert dataset_digest({"shards": shards[::-1]}) != by_hand


def test_rows_of_one_object_on_different_test_sets_are_named():
    pn = replace(row(), method="pn", test_digest="a" * 16)
    dg = replace(row(), test_digest="a" * 16)
    assert mixed_test_sets([pn, dg, replace(row(name="011_banana"), test_digest="b" * 16)]) == []
    assert mixed_test_sets([pn, replace(dg, test_digest="c" * 16)]) == [
        "drill synthetic: rows scored on different test sets (pn geodesic: n 900 / 140, "
        "aaaaaaaaaaaaaaaa, dg geodesic: n 900 / 140, cccccccccccccccc)"]
    undigested = replace(pn, test_digest=None)
    assert mixed_test_sets([undigested, dg]) == []  # same counts: no sign of another set
    (line,) = mixed_test_sets([replace(undigested, n_low=901, n_moderate=139), dg])
    assert "pn geodesic: n 901 / 139, no digest" in line
    assert mixed_test_sets([pn, replace(dg, test="real-scan", test_digest="d" * 16)]) == []


def test_markdown_puts_the_paper_figures_beside_ours():
    lines = markdown([row(), row(name="019_pitcher_base")]).splitlines()
    assert lines[2] == ("| drill | DG | geodesic | synthetic | 2.2 / 3.0 | - / - | 900 / 140 "
                        "| 4.3 / 2.6 | not met (moderate) | 3.0 (40) | 15 | 20,000 |")
    assert lines[3].startswith("| pitcher | DG |") and "| - | no paper row |" in lines[3]


def test_add_writes_a_row_from_a_real_report(tiny_runs, drill80, tmp_path, capsys):
    report = tmp_path / "report"
    assert eval_main(["--checkpoint", str(tiny_runs["pn"]), "--data", str(drill80),
                      "--object", "drill", "--out", str(report)]) == 0
    table = tmp_path / "table1.json"
    assert main(["add", "--table", str(table), "--report", str(report), "--checkpoint",
                 str(tiny_runs["pn"]), "--method", "pn", "--test", "synthetic",
                 "--train-data", str(drill80), "--command", "eval-run ..."]) == 0
    (r,) = read_table(table)
    bins = {b["label"]: b for b in json.loads((report / "metrics.json").read_text())
            ["methods"]["pn"]["rot_err_deg"]["paper_bins"]}
    assert (r.method, r.epochs, r.train_frames) == ("pn", 1, 80)
    assert r.n_low == bins["low"]["n"] and r.low == pytest.approx(bins["low"]["mean"], abs=1e-3)
    assert main(["add", "--table", str(table), "--report", str(tmp_path), "--checkpoint",
                 str(tiny_runs["pn"]), "--method", "pn", "--test", "synthetic",
                 "--train-data", str(drill80), "--command", "c"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("eval.table1: --report") and read_table(table) == [r]
