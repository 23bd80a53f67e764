"""The granratchet command: one clear line and exit status 2 for bad input, JSON on stdout."""

import subprocess
import sys

import pytest

import tomli_w

from granratchet_md.cli import main

from .conftest import small_dict
from .test_spec import BAD


def write_toml(path, data):
    path.write_text(tomli_w.dumps(data))
    return path


@pytest.mark.parametrize("overrides,field,what", BAD, ids=[b[2] for b in BAD])
def test_check_rejects_bad_input_with_exit_2_naming_the_field(tmp_path, capsys, overrides, field, what):
    path = write_toml(tmp_path / "bad.toml", small_dict(**overrides))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("granratchet: error: ") and field in err


def test_check_prints_the_resolved_spec_and_time_scales(capsys):
    assert main(["check", "triangle"]) == 0
    out = capsys.readouterr().out
    assert "[object]" in out and "mass = 100.0" in out and "regime   = iii" in out


def test_presets_list_and_show(capsys):
    assert main(["presets"]) == 0
    assert "triangle" in capsys.readouterr().out
    assert main(["presets", "piston"]) == 0
    assert 'shape = "piston"' in capsys.readouterr().out
    assert main(["presets", "nope"]) == 2


@pytest.mark.parametrize("argv", [["run", "triangle", "--engine", "nope"], ["run", "triangle"],
                                  ["frobnicate"], ["run", "triangle", "--engine", "dsmc", "--seed", "-3"],
                                  ["check", "/no/such/file.toml"]])
def test_bad_command_lines_exit_2_with_one_line(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("granratchet: error:") and "\n" not in err


def test_console_script_never_prints_a_traceback(tmp_path):
    path = write_toml(tmp_path / "bad.toml", small_dict(**{"gas.restitution": 1.5}))
    proc = subprocess.run([sys.executable, "-m", "granratchet_md.cli", "check", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "gas.restitution" in proc.stderr
