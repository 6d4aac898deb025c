"""Table 1: docs/results/table1.json's rows from eval-run reports, replaced by key, rendered
per test beside the paper's; reports in the paper's layout with the paper's numbers as
docs/design.md gives them; the command's one-line errors."""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import replace

import pytest

from eval.cli import main as eval_main
from eval.table1 import (
    CLEAN,
    PAPER_TABLE1,
    Table1Error,
    Table1Row,
    dataset_digest,
    judged,
    main,
    markdown,
    mixed_test_sets,
    paper_layout,
    read_table,
    report_rows,
    row_from_report,
    upsert,
    write_table,
)
from tests.helpers import ROOT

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
    assert judged(plain) == (80.0, 90.0)  # the paper's loss: the plain error
    assert plain.moderate_under_half == 3.0  # of the plain error, (30 x 2 + 10 x 6) / 40
    symmetric = {"config": {"arch": "dg", "loss": "symmetric"}, "history": [{}] * 15}
    aware = row(symmetric, name="052_extra_large_clamp", low=80.0, moderate=90.0, sym=(3.0, 9.0))
    assert aware.loss == "symmetric" and judged(aware) == (3.0, 9.0)
    assert aware.moderate_under_half == 1.5  # of the symmetry-aware error (halved fine bins)
    lines = markdown([aware]).splitlines()
    assert lines[4] == "| DG | clamp | symmetric | 3.0 | 1.5 | 9.0 | 20,000 | 15 | 34.1 / 68.2 |"
    assert "symmetry-aware" in lines[-1]
    assert Table1Row.from_json(aware.to_json()) == aware


def test_bad_reports_are_refused_by_what_is_wrong():
    with pytest.raises(Table1Error, match="003_cracker_box"):
        row(name="003_cracker_box")
    with pytest.raises(Table1Error, match="--method 'pn'.*dg_drill"):
        row_from_report(metrics(), "pn", CHECKPOINT, 1, "synthetic", "c")
    with pytest.raises(Table1Error, match="--test 'real'"):
        row_from_report(metrics(), "dg_drill", CHECKPOINT, 1, "real", "c")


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


SL, SCAN_SL = "built-in, structured-light", "registered scan, structured-light"


def test_the_training_is_in_the_key_and_a_row_without_it_is_clean_depth_of_the_built_in(tmp_path):
    clean = replace(row(), method="pn")
    sl, scan_sl = replace(clean, training=SL, low=5.0), replace(clean, training=SCAN_SL)
    assert len({clean.key, sl.key, scan_sl.key}) == 3
    assert (clean.depth, sl.depth, scan_sl.depth) == ("clean depth", "structured-light",
                                                      "structured-light")
    banana, dg = row(name="011_banana"), row()
    rows = upsert(upsert(upsert(upsert(upsert([], scan_sl), sl), clean), banana), dg)
    # clean depth first in the object's rows, then the built-in's structured-light, the scan's
    assert rows == [banana, dg, clean, sl, scan_sl]
    assert upsert(rows, replace(sl, low=6.0))[3].low == 6.0 and len(upsert(rows, sl)) == 5
    path = tmp_path / "table1.json"
    write_table(path, rows)
    stored = json.loads(path.read_text())["rows"]
    assert [r["training"] for r in stored] == [CLEAN, CLEAN, CLEAN, SL, SCAN_SL]
    assert read_table(path) == rows
    del stored[2]["training"]  # a row written before the field
    path.write_text(json.dumps({"schema": "rotsim.table1/1", "rows": stored}))
    assert read_table(path)[2] == clean
    stored[3]["training"] = "built-in, time-of-flight"
    path.write_text(json.dumps({"schema": "rotsim.table1/1", "rows": stored}))
    with pytest.raises(Table1Error, match="training 'built-in, time-of-flight': expected one "
                                          "of built-in, clean depth; "):
        read_table(path)


def test_markdown_names_a_rows_training_after_its_object_and_leaves_the_others_as_they_were():
    clean = replace(row(), method="pn")
    before = markdown([clean, row()])
    text = markdown([replace(clean, training=SCAN_SL, low=9.0), row(),
                     replace(clean, training=SL, low=5.0), clean])
    lines = text.splitlines()
    assert lines[:6] == before.splitlines()  # the clean-depth rows come first, unchanged
    assert lines[6:] == [
        "| PN | drill (built-in, structured-light) | geodesic | 5.0 | 3.0 | 3.0 | 20,000 | 15 "
        "| 6.5 / 13 |",
        "| PN | drill (registered scan, structured-light) | geodesic | 9.0 | 3.0 | 3.0 | 20,000 "
        "| 15 | 6.5 / 13 |",
        "",
        "A row with its training in brackets was trained on frames of that object model and "
        "depth model (studies/14_real_drill/sensor_models.sh) and is scored on held-out frames "
        "of that depth; the others on clean depth of the built-in objects."]


def test_rows_of_structured_light_training_are_compared_on_their_own_test_set():
    clean = replace(row(), method="pn", test_digest="a" * 16)
    sl = replace(clean, training=SL, test_digest="e" * 16, n_low=1000)
    scan_sl = replace(sl, training=SCAN_SL)
    assert mixed_test_sets([clean, replace(clean, method="dg"), sl, scan_sl]) == []
    assert mixed_test_sets([clean, sl, replace(scan_sl, test_digest="f" * 16)]) == [
        "drill synthetic (structured-light): rows scored on different test sets (pn geodesic "
        "(built-in, structured-light): n 1000 / 140, eeeeeeeeeeeeeeee, pn geodesic (registered "
        "scan, structured-light): n 1000 / 140, ffffffffffffffff)"]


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


def test_markdown_is_one_table_per_test_with_the_paper_row_beside_each_of_ours():
    scan = replace(row(name="011_banana", low=40.0), test="real-scan", n_moderate=0)
    text = markdown([row(name="019_pitcher_base"), scan, row(), replace(row(), method="pn")])
    assert text == markdown([replace(row(), method="pn"), row(), scan,
                             row(name="019_pitcher_base")])  # in the table's order, whatever
    assert text.splitlines() == [
        "**synthetic** test: mean rotation error (degrees)",
        "",
        "| method | object | loss | low, O < 0.2 | moderate, 0.2 <= O < 0.5 "
        "| moderate, O >= 0.2 | train frames | epochs | paper +gt: low / moderate |",
        "|---|---|---|---:|---:|---:|---:|---:|---|",
        # the paper's DG+gt drill row is 4.3 / 2.6, PN+gt 6.5 / 13 (docs/design.md)
        "| DG | drill | geodesic | 2.2 | 3.0 | 3.0 | 20,000 | 15 | 4.3 / 2.6 |",
        "| PN | drill | geodesic | 2.2 | 3.0 | 3.0 | 20,000 | 15 | 6.5 / 13 |",
        "| DG | pitcher | geodesic | 2.2 | 3.0 | 3.0 | 20,000 | 15 | - |",  # not in the paper
        "",
        "**real-scan** test: mean rotation error (degrees)",
        "",
        "| method | object | loss | low, O < 0.2 | moderate, 0.2 <= O < 0.5 "
        "| moderate, O >= 0.2 | train frames | epochs | paper +gt: low / moderate |",
        "|---|---|---|---:|---:|---:|---:|---:|---|",
        "| DG | banana | geodesic | 40.0 | 3.0 | - | 20,000 | 15 | 7.1 / 9.8 |"]
    assert markdown([]) == ""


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
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eval.table1: --report {tmp_path}: expected eval-run's metrics.json")
    assert "\n" not in err and read_table(table) == [r]
    assert main(["add", "--table", str(table), "--report", str(report), "--checkpoint",
                 str(tiny_runs["pn"]), "--method", "pn", "--test", "synthetic",
                 "--train-data", str(drill80), "--command", "c", "--training",
                 "registered scan, structured-light"]) == 0
    assert capsys.readouterr().out.startswith("eval.table1: pn drill synthetic (geodesic; "
                                              "registered scan, structured-light): ")
    assert [x.training for x in read_table(table)] == [CLEAN, SCAN_SL]  # beside the first
    assert main(["markdown", str(table)]) == 0
    out = capsys.readouterr().out
    assert "| PN | drill | geodesic |" in out
    assert "| PN | drill (registered scan, structured-light) | geodesic |" in out
    assert main(["markdown", str(tmp_path / "none.json")]) == 2  # not an empty table
    assert capsys.readouterr().err.strip() == (f"eval.table1: {tmp_path / 'none.json'}: no such "
                                               "table (docs/results/table1.json's format)")


def report(name: str = "035_power_drill") -> dict:
    """An eval-run metrics.json of two methods, DG's moderate bin empty."""
    def bins(low_mean: float, moderate_mean: float, n_moderate: int = 4) -> list[dict]:
        return [{"label": "low", "n": 10, "mean": low_mean},
                {"label": "moderate", "n": n_moderate, "mean": moderate_mean}]
    return {"object": {"name": name}, "test_data": "synthetic t",
            "methods": {"pn": {"rot_err_deg": {"paper_bins": bins(7.25, 19.96)}},
                        "dg": {"rot_err_deg": {"paper_bins": bins(3.0, 0.0, n_moderate=0)}}}}


def test_paper_numbers_are_those_of_docs_design():
    text = (ROOT / "docs/design.md").read_text()
    for method, cells in PAPER_TABLE1.items():
        line = re.search(rf"^\| {re.escape(method)} \|(.*)\|$", text, re.M).group(1)
        documented = [tuple(float(v) for v in cell.split("/")) for cell in line.split("|")]
        assert documented == [cells[c] for c in ("banana", "drill", "clamp")]


def test_reports_land_in_their_object_column_rounded_and_empty_bins_dashed():
    assert dict(report_rows(report())) == {
        "PN (ours; synthetic t; n = 10 / 4)": {"drill": "7.2 / 20.0"},
        "DG (ours; synthetic t; n = 10 / 0)": {"drill": "3.0 / -"}}
    table = paper_layout([report()]).splitlines()
    assert table[0] == "| method | banana | drill | clamp |"
    assert "| PN (ours; synthetic t; n = 10 / 4) |  | 7.2 / 20.0 |  |" in table
    assert "| DG+gt (paper, YCB-Video) | 7.1 / 9.8 | 4.3 / 2.6 | 34.1 / 68.2 |" in table
    with pytest.raises(Table1Error, match="019_pitcher_base"):  # no column in the paper's
        report_rows(report("019_pitcher_base"))


def test_paper_prints_the_layout_and_every_bad_input_is_one_line_naming_it(tmp_path, capsys):
    good = tmp_path / "metrics.json"
    good.write_text(json.dumps(report()))
    assert main(["paper", str(good)]) == 0
    assert "7.2 / 20.0" in capsys.readouterr().out
    not_json, not_metrics, elsewhere = (tmp_path / "a.json", tmp_path / "b.json",
                                        tmp_path / "c.json")
    not_json.write_text("{")
    not_metrics.write_text("[]")
    elsewhere.write_text(json.dumps(report("003_cracker_box")))
    for argv, named in ((["paper", str(good), str(not_json)], f"{not_json}: expected eval-run"),
                        (["paper", str(not_metrics)], f"{not_metrics}: expected eval-run"),
                        (["paper", str(tmp_path / "none.json")], "none.json: expected"),
                        (["paper", str(elsewhere)], "'003_cracker_box' is not in Table 1"),
                        (["markdown", str(not_json)], f"{not_json}: not JSON")):
        assert main(argv) == 2
        captured = capsys.readouterr()
        err = captured.err.strip()
        assert err.startswith("eval.table1: ") and named in err and "\n" not in err, err
        assert captured.out == ""
