"""Table 1's layout: the paper's numbers as docs/design.md gives them, our rows from metrics."""

import json
import re

import pytest

from eval.paper_table import PAPER_TABLE1, main, markdown, our_rows
from tests.helpers import ROOT


def metrics(name: str = "035_power_drill") -> dict:
    def bins(low_mean: float, moderate_mean: float, n_moderate: int = 4) -> list[dict]:
        return [{"label": "low", "n": 10, "mean": low_mean},
                {"label": "moderate", "n": n_moderate, "mean": moderate_mean}]
    return {"object": {"name": name}, "test_data": "synthetic t",
            "methods": {"pn": {"rot_err_deg": {"paper_bins": bins(7.25, 19.96)}},
                        "dg": {"rot_err_deg": {"paper_bins": bins(3.0, 0.0, n_moderate=0)}}}}


def test_paper_numbers_are_those_of_docs_design():
    text = (ROOT / "docs/design.md").read_text()
    for method, cells in PAPER_TABLE1.items():
        row = re.search(rf"^\| {re.escape(method)} \|(.*)\|$", text, re.M).group(1)
        documented = [tuple(float(v) for v in cell.split("/")) for cell in row.split("|")]
        assert documented == [cells[c] for c in ("banana", "drill", "clamp")]


def test_our_rows_land_in_the_object_column_rounded_and_empty_bins_dashed():
    rows = dict(our_rows(metrics()))
    assert rows == {"PN (ours; synthetic t; n = 10 / 4)": {"drill": "7.2 / 20.0"},
                    "DG (ours; synthetic t; n = 10 / 0)": {"drill": "3.0 / -"}}
    table = markdown([metrics()]).splitlines()
    assert table[0] == "| method | banana | drill | clamp |"
    assert "| PN (ours; synthetic t; n = 10 / 4) |  | 7.2 / 20.0 |  |" in table
    assert "| DG+gt (paper, YCB-Video) | 7.1 / 9.8 | 4.3 / 2.6 | 34.1 / 68.2 |" in table


def test_an_object_outside_table_1_is_refused():
    with pytest.raises(ValueError, match="003_cracker_box"):
        our_rows(metrics("003_cracker_box"))


def test_cli_prints_the_table_and_fails_in_one_line_on_a_bad_file(tmp_path, capsys):
    good = tmp_path / "metrics.json"
    good.write_text(json.dumps(metrics()))
    assert main([str(good)]) == 0
    assert "7.2 / 20.0" in capsys.readouterr().out
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eval.paper_table: {bad}: expected eval-run's metrics.json")
    assert "\n" not in err
