"""eval-run with BOP's scores: a model of examples/ scored and written as a BOP results file,
that file scored again as a method of its own, a user's failing model named with its case
while the others are reported, and a malformed results file named by line and field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eval.bop_results import HEADER, read_bop_results
from eval.cli import main as eval_main
from eval.cli import results_paths, write_estimates
from eval.evaluate import MethodRun
from eval.testsets import Case, ShardFrameRef, TestSet
from learn.data import DataError

AXES = "examples.principal_axes:factory"
RANDOM = "examples.random_rotations:factory"


@pytest.fixture(scope="module")
def scored(reference, tmp_path_factory):
    """eval-run of the two example models with BOP scores and results files."""
    tmp = tmp_path_factory.mktemp("bop")
    assert eval_main(["--model", AXES, "--model", RANDOM, "--data", str(reference),
                      "--object", "drill", "--bop-scores", "--bop-results-out",
                      str(tmp / "est.csv"), "--out", str(tmp / "r")]) == 0
    return tmp


def test_every_method_gets_bop_scores_per_bin_and_a_results_file(scored):
    metrics = json.loads((scored / "r" / "metrics.json").read_text())
    for method in ("principal_axes", "random_rotations"):
        bop = metrics["methods"][method]["bop"]
        assert bop["n"] == metrics["cases"]
        assert bop["ar"] == pytest.approx((bop["ar_vsd"] + bop["ar_mssd"] + bop["ar_mspd"]) / 3)
        assert [b["label"] for b in bop["paper_bins"]] == ["low", "moderate"]
        assert sum(b["n"] for b in bop["fine_bins"]) == metrics["cases"]
    axes, random = (metrics["methods"][m]["bop"]["ar"] for m in ("principal_axes",
                                                                 "random_rotations"))
    assert axes > random
    assert "### BOP scores" in (scored / "r" / "report.md").read_text()
    written = read_bop_results(scored / "est_principal-axes.csv")
    assert len(written) == metrics["cases"] and {e.obj_id for e in written} == {15}
    assert (scored / "est_random-rotations.csv").read_text().startswith(HEADER + "\n")


def test_a_results_file_scores_as_its_method_did(scored, reference, tmp_path):
    results = tmp_path / "axes_ycbv-test.csv"
    results.write_text((scored / "est_principal-axes.csv").read_text())
    assert eval_main(["--results", str(results), "--data", str(reference), "--object", "drill",
                      "--out", str(tmp_path / "r")]) == 0
    again = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"]["axes"]
    before = json.loads((scored / "r" / "metrics.json").read_text())["methods"][
        "principal_axes"]
    for key in ("ar", "ar_vsd", "ar_mssd", "ar_mspd"):
        assert again["bop"][key] == pytest.approx(before["bop"][key], abs=1e-9)
    assert again["rot_err_deg"]["all"]["mean"] == pytest.approx(
        before["rot_err_deg"]["all"]["mean"], abs=1e-6)


def test_a_failing_model_is_named_and_the_others_reported(reference, tmp_path, monkeypatch,
                                                          capsys):
    (tmp_path / "failing_model_for_test.py").write_text(
        "import numpy as np\n"
        "def factory(name, points):\n"
        "    def predict(segments):\n"
        "        if len(segments) == 1 and len(segments[0]) == 0:\n"
        "            return np.eye(3)[None]\n"
        "        return np.full((len(segments), 3, 3), np.nan)\n"
        "    return predict\n")
    monkeypatch.chdir(tmp_path)
    code = eval_main(["--model", "failing_model_for_test:factory", "--model", RANDOM,
                      "--data", str(reference), "--object", "drill", "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert err[0].startswith("eval-run: error: failing_model_for_test: predict returned a "
                             "rotation that is not finite for case shard-00000.h5:")
    assert err[0].endswith("(left out of the report)")
    methods = json.loads((tmp_path / "r" / "metrics.json").read_text())["methods"]
    assert list(methods) == ["random_rotations"]


def test_a_malformed_results_file_is_one_line(reference, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text(f"{HEADER}\n0,0,15,1,1 0 0 0 1 0 0 0 1,0 0 900,-1\n0,1,15,1,1 0 0,0 0 0,-1\n")
    assert eval_main(["--results", str(bad), "--data", str(reference), "--object", "drill",
                      "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"eval-run: error: {bad}, line 3, field R: expected 9 numbers separated "
                   "by spaces, got '1 0 0'")


def test_results_files_are_named_per_method_and_a_sweep_is_refused(tmp_path):
    assert results_paths("out/r.csv", ["pn"]) == [Path("out/r.csv")]
    assert results_paths("out/r.csv", ["pn (last)", "dg'"]) == [Path("out/r_pn-last.csv"),
                                                              Path("out/r_dg.csv")]
    case = Case(ShardFrameRef(Path("a.h5"), 0), 0.1, np.zeros((0, 3)), np.zeros(3), np.eye(4),
                group="O=0.20", K=np.eye(3), size=(640, 480), bop_id=(0, 0, 0))
    sweep = TestSet([case], None, np.zeros((1, 3)), {}, "sweep")
    with pytest.raises(DataError, match=r"a sweep's levels \(a benchmark's parts\) share BOP"):
        write_estimates(tmp_path / "r.csv", sweep, [MethodRun("pn", [np.eye(4)])])
