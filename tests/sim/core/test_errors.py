"""The shared errors (sim/core/errors.py): one line on stderr, exit code 2."""

from sim.core.errors import ConfigError, ExportError, fail


def test_fail_prints_one_line_and_returns_2(capsys):
    assert fail("sim-export", ExportError("--split: expected a folder name")) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == "sim-export: error: --split: expected a folder name\n"


def test_errors_are_value_errors():
    assert issubclass(ConfigError, ValueError) and issubclass(ExportError, ValueError)
