"""The granratchet command: one clear line and exit status 2 for bad input, JSON on stdout."""

import json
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


def test_a_closed_stdout_ends_quietly(tmp_path):
    """`granratchet check triangle | head -1`: the reader leaves before the output is written;
    the command stops with status 141 and prints nothing on stderr (no "Broken pipe")."""
    proc = subprocess.Popen([sys.executable, "-m", "granratchet_md.cli", "check", "triangle"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()                      # the reader is gone before anything is written
    err = proc.stderr.read().decode()
    assert proc.wait() == 141
    assert err == "", err


def test_presets_print_whole_descriptions(capsys):
    assert main(["presets"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    # the triangle preset's comment spans three lines; its last words must be there
    assert lines["triangle"].rstrip().endswith("the object's velocity is a Markov process.")


@pytest.mark.parametrize("argv", [
    ["run", "triangle", "--engine", "edmd", "--out", "{missing}/run.h5"],
    ["run", "triangle", "--engine", "dsmc", "--out", "{file}/run.h5"],
    ["run", "triangle", "--engine", "dsmc", "--checkpoint", "{missing}/run.npz"],
    ["validate", "-o", "{file}/val"],
    ["report", "{tmp}", "-o", "{file}/report"],
])
def test_unwritable_outputs_fail_at_once_naming_the_path(tmp_path, capsys, monkeypatch, argv):
    """An output that cannot be written is refused before any run starts: exit 2, one line
    naming the option and the path, no engine called."""
    import granratchet_md.cli as cli
    import validation.runner

    def must_not_run(*args, **kwargs):
        raise AssertionError("an engine ran although the output cannot be written")

    monkeypatch.setattr(cli, "get_engine", lambda name: must_not_run)
    monkeypatch.setattr(validation.runner, "run_sweep", must_not_run)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [a.format(missing=tmp_path / "no" / "such", file=a_file, tmp=tmp_path) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("granratchet: error: ")
    option = "--checkpoint" if "--checkpoint" in argv else ("--out" if "--out" in argv else "-o")
    assert option in err and str(tmp_path) in err


def test_a_short_run_warns_that_its_object_statistics_have_not_converged(tmp_path, capsys):
    spec = small_dict(**{"run.duration": 30.0, "run.equilibration": 5.0})
    path = write_toml(tmp_path / "short.toml", spec)
    assert main(["run", str(path), "--engine", "dsmc", "--json", "--quiet"]) == 0
    captured = capsys.readouterr()
    warning = [line for line in captured.err.splitlines() if line.startswith("granratchet: warning:")]
    assert len(warning) == 1 and "not converged" in warning[0] and "relaxation times" in warning[0]
    assert json.loads(captured.out)["diagnostics"]["warnings"]
    long_spec = small_dict(**{"run.duration": 1.0e4, "run.equilibration": 100.0})   # 200 tau_b
    assert main(["run", str(write_toml(tmp_path / "long.toml", long_spec)), "--engine", "dsmc", "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err
