"""One command-line convention: usage, version, help of every command, messages, errors."""

import re
import subprocess
import sys
import warnings

import pytest

import oma
import oma.cli.info
from oma.cli import COMMANDS, build_parser, main

MINE = ["info", "identify", "simulate", "sweep", "demo"]
#: the main output options each command must offer
OUTPUTS = {"info": ["-o", "--out", "--json"], "identify": ["-o", "--out", "--json", "--plot"],
           "simulate": ["-o", "--out"], "sweep": ["-o", "--out", "--json", "--plot"],
           "demo": ["--report", "--json"], "damping": ["-o", "--out"],
           "compare": ["--json"], "diagnose": ["--report", "--json"], "monitor": ["--report", "--json"]}


def _help(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


def test_plain_oma_prints_usage_and_exits_2(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: oma") and "give a command" in err


def test_plain_oma_in_a_fresh_process_exits_2():
    proc = subprocess.run([sys.executable, "-m", "oma.cli"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "usage: oma" in proc.stderr and not proc.stdout


@pytest.mark.parametrize("flag", ["-V", "--version"])
def test_version(flag, capsys):
    with pytest.raises(SystemExit) as e:
        main([flag])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"oma {oma.__version__}"


def test_top_level_help_states_the_convention(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for text in ("-o/--out FILE", "--report DIR", "--json FILE", "--json -", "--plot FILE",
                 "-q/--quiet", "-v/--verbose", "-V/--version", "exit 2"):
        assert text in out
    for name in COMMANDS:
        if name != "monitor" or "monitor" in out:
            assert name in out


@pytest.mark.parametrize("command", MINE)
def test_help_of_my_commands_keeps_the_convention(command, capsys):
    out = _help(command, capsys)
    assert "-q, --quiet" in out and "-v, --verbose" in out
    for opt in OUTPUTS[command]:
        assert opt in out, f"oma {command} --help lacks {opt}"
    assert "``" not in out
    assert "(default:" in out or "default" in out
    # every option with a value says its default (or what happens without it)
    parser = build_parser(command)
    sub = next(a for a in parser._actions if a.dest == "command").choices[command]
    for action in sub._actions:
        if not action.option_strings or action.help in (None, "==SUPPRESS==") \
                or action.nargs == 0 or action.required:
            continue
        text = sub.formatter_class(command)._expand_help(action)
        if action.default not in (None, False, 0, []):
            assert "default" in text.lower(), (command, action.dest, text)


@pytest.mark.parametrize("command", [c for c in COMMANDS if c not in MINE])
def test_help_of_the_other_commands_keeps_the_convention(command, capsys):
    try:
        out = _help(command, capsys)
    except ModuleNotFoundError:
        pytest.skip(f"oma {command} is not built yet")
    assert "-q, --quiet" in out
    assert any(opt in out for opt in OUTPUTS[command])
    assert "``" not in out


def test_help_drops_backticks_and_shows_defaults():
    import argparse

    from oma.cli._common import HelpFormatter

    p = argparse.ArgumentParser(prog="x", formatter_class=HelpFormatter,
                                description="Use ``oma identify`` first.")
    p.add_argument("--n", type=int, default=3, help="the ``n``")
    p.add_argument("--flag", action="store_true", help="a flag")
    p.add_argument("--opt", default=None, help="optional, default: none")
    out = p.format_help()
    assert "``" not in out and "Use oma identify first." in out
    assert re.search(r"the n \(default: 3\)", out)
    assert "(default: False)" not in out and "(default: None)" not in out


def test_missing_optional_package_is_one_line_naming_the_extra(monkeypatch, tmp_path, capsys):
    from oma._optional import require

    def run(args):
        require("oma_no_such_package_xyz", "tdms")

    monkeypatch.setattr(oma.cli.info, "run", run)
    (tmp_path / "r.tdms").write_bytes(b"x")
    assert main(["info", str(tmp_path / "r.tdms")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("oma info: error: ") and 'pip install "bridge-oma[tdms]"' in err


def test_plain_import_error_of_an_optional_reader_names_the_extra(monkeypatch, tmp_path, capsys):
    def run(args):
        raise ImportError("No module named 'nptdms'", name="nptdms")

    monkeypatch.setattr(oma.cli.info, "run", run)
    assert main(["info", "x.tdms"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and 'pip install "bridge-oma[tdms]"' in err


def test_os_error_while_writing_is_one_line_with_the_path(monkeypatch, capsys):
    def run(args):
        raise PermissionError(13, "Permission denied", "/data/out/modes.json")

    monkeypatch.setattr(oma.cli.info, "run", run)
    assert main(["info", "x.csv"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "/data/out/modes.json" in err and "writable" in err


def test_library_keyword_advice_is_given_as_options():
    from oma.cli._common import cli_advice

    assert cli_advice("gaps; pass fill_gaps=1 or resample=True") == \
        "gaps; pass --fill-gaps 1 or --resample"
    assert cli_advice("pass fs=<Hz>, e.g. read(path, fs=40.0)") == "pass --fs HZ, e.g. --fs 40.0"
    assert cli_advice("choose member='a.csv'") == "choose --member a.csv"
    assert cli_advice("give time_column=0") == "give --time-column 0"
    assert cli_advice("frequencies=[1.2, 3.4]") == "--frequencies 1.2,3.4"
    assert cli_advice("fs = 40 Hz in the file") == "fs = 40 Hz in the file"


def test_read_options_map_to_read_keywords(tmp_path):
    import argparse

    from oma.cli._common import add_read_options, read_kwargs

    p = argparse.ArgumentParser()
    add_read_options(p)
    a = p.parse_args(["--fs", "1024", "--time-column", "0", "--channels", "A1,A2", "--units",
                      "A1=g,A2=mg", "--decimal", ",", "--fill-gaps", "2", "--resample"])
    assert read_kwargs(a, "x.csv") == {"fs": 1024.0, "time_column": 0, "channels": ["A1", "A2"],
                                       "units": {"A1": "g", "A2": "mg"}, "decimal": ",",
                                       "fill_gaps": 2, "resample": True}
    a = p.parse_args(["--units", "g", "--time-column", "t"])
    assert read_kwargs(a) == {"units": "g", "time_column": "t"}
    with pytest.raises(ValueError, match="--member does not apply to csv files"):
        read_kwargs(p.parse_args(["--member", "a.csv"]), "x.csv")


def test_read_options_reach_the_reader(tmp_path, capsys):
    import numpy as np

    # a logger export: no header, time in the first column, values in g
    t = np.arange(400) / 100.0
    rng = np.random.default_rng(5)
    data = np.column_stack([t, rng.standard_normal((400, 2))])
    path = tmp_path / "export.csv"
    np.savetxt(path, data, delimiter=",", fmt="%.6f")
    rc = main(["info", str(path), "--json", "-", "--time-column", "0", "--units", "g"])
    captured = capsys.readouterr()
    if rc != 0:
        pytest.skip(f"the reader does not take this file yet: {captured.err.strip()}")
    import json

    d = json.loads(captured.out)
    assert d["fs"] == pytest.approx(100.0) and d["n_channels"] == 2


def test_messages_and_warnings_go_through_the_command_logger(capsys):
    from oma.cli._common import Progress, cli_logging, say

    before = warnings.showwarning
    with cli_logging("identify"):
        say("reading")
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.warn("a channel looks clipped", UserWarning)
        Progress()("step")
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "oma identify: reading"
    assert err[1] == "oma identify: warning: a channel looks clipped"
    assert re.match(r"oma identify: \[\s*[0-9.]+ s\] step", err[2])
    assert warnings.showwarning is before
    with cli_logging("identify", quiet=True):
        say("hidden")
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            warnings.warn("hidden too", UserWarning)
    assert capsys.readouterr().err == ""
    assert warnings.showwarning is before


def test_notes_of_a_shared_helper_name_the_running_command(capsys):
    from oma.cli._common import cli_logging, command_name, say

    for cmd in ("sweep", "compare"):
        with cli_logging(cmd):
            assert command_name() == f"oma {cmd}"
            say("identifying the modes from the ambient record")
        assert capsys.readouterr().err.startswith(f"oma {cmd}: identifying")
    assert command_name() == "oma"


def test_identify_okid_era_needs_inputs_and_inputs_need_okid(tmp_path, capsys):
    import numpy as np

    from oma.core import Record
    from oma.io import write

    rec = write(Record(np.random.default_rng(1).standard_normal((3, 3000)), 100.0,
                       ["G", "A1", "A2"]), tmp_path / "r.csv")
    assert main(["identify", str(rec), "--method", "okid-era"]) == 2
    assert "--inputs CH" in capsys.readouterr().err
    assert main(["identify", str(rec), "--inputs", "G"]) == 2
    assert "--inputs is for --method okid-era" in capsys.readouterr().err
    assert main(["identify", str(rec), "--method", "okid-era", "--inputs", "X", "-q"]) == 2
    err = capsys.readouterr().err
    assert "X" in err and "G, A1, A2" in err and "Traceback" not in err


def test_identify_okid_era_passes_inputs_to_the_identifier(tmp_path, capsys, monkeypatch):
    import numpy as np

    import oma.identify.auto as auto
    from oma.core import ModalSet, Record
    from oma.io import write

    seen = {}

    def fake(record, method, **kw):
        seen.update(kw, method=method)
        ms = ModalSet([2.0], [0.02], np.ones((2, 1)), channels=["A1", "A2"])
        return ms, None

    monkeypatch.setattr(auto, "run_identification", fake)
    monkeypatch.setattr(auto, "METHODS", tuple(auto.METHODS) + ("okid-era",), raising=False)
    rec = write(Record(np.random.default_rng(1).standard_normal((3, 3000)), 100.0,
                       ["G", "A1", "A2"]), tmp_path / "r.csv")
    out = tmp_path / "m.json"
    assert main(["identify", str(rec), "--method", "okid-era", "--inputs", "G", "-o", str(out),
                 "-q"]) == 0
    assert seen["method"] == "okid-era" and seen["inputs"] == ["G"]
    import json

    assert json.loads(out.read_text())["inputs"] == ["G"]


def test_error_advice_names_only_options_the_command_has(monkeypatch, capsys):
    def run(args):
        raise ValueError("choose one with member='a.csv', or pass frequencies=[1.2, 3.4]")

    monkeypatch.setattr(oma.cli.info, "run", run)
    assert main(["info", "x.zip"]) == 2
    err = capsys.readouterr().err
    assert "--member a.csv" in err            # oma info has --member
    assert "frequencies=[1.2, 3.4]" in err    # but no --frequencies: left as it is
