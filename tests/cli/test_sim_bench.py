"""sim-bench's command line: one-line errors, a check that names what is missing."""

from __future__ import annotations

import pytest

from sim.cli.bench import main


@pytest.mark.parametrize("argv, message", [
    (["occ-v0", "--out", "x"], "benchmark 'occ-v0': expected one of rotsim-occ-v1"),
    (["rotsim-occ-v1", "--out", "x", "--only", "mug"], "--only mug: rotsim-occ-v1 holds"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sim-bench: error: ") and message in err and "\n" not in err


def test_a_check_of_a_folder_without_the_render_names_the_first_part(tmp_path, capsys):
    assert main(["rotsim-occ-v1", "--check", str(tmp_path), "--only", "banana"]) == 1
    err = capsys.readouterr().err
    assert "011_banana/natural-random frame 0: not rendered" in err


def test_a_check_of_a_missing_folder_says_so(tmp_path, capsys):
    assert main(["rotsim-occ-v1", "--check", str(tmp_path / "none")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_one_job_at_a_time(capsys):
    with pytest.raises(SystemExit):
        main(["rotsim-occ-v1", "--out", "a", "--check", "b"])
    assert "not allowed with argument" in capsys.readouterr().err
