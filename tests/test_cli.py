"""The command line: the demo writes its files; bad input exits 2 in one line, writes nothing."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nanostage.cli import UsageError, build_parser, main


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *args], capture_output=True, text=True
    )


def test_friction_tour_writes_plot_and_summary(tmp_path):
    out = tmp_path / "demo"
    assert main(["friction-tour", "--out", str(out)]) == 0
    assert (out / "friction_models.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["models"]) == {
        "Coulomb",
        "Stribeck",
        "Dahl",
        "LuGre",
        "ElastoPlastic",
        "GMS",
    }
    # every model slides at ~Fc + sigma2 v at 1 mm/s except Dahl (Fc), Coulomb (Fc + sigma2 v)
    for name, force in summary["steady_state_at_1mm_per_s_n"].items():
        assert 1.0 <= force <= 1.5 + 1e-3, name
    assert not list(out.glob(".*"))  # no staging leftovers


def test_out_that_is_a_file_is_refused_in_one_line(tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("keep me")
    proc = _run("friction-tour", "--out", str(target))
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "--out" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert target.read_text() == "keep me"


def test_unknown_option_and_command_exit_2(tmp_path):
    for argv in (["friction-tour", "--bogus"], ["frobnicate"], [], ["simulate", "-x"]):
        proc = _run(*argv)
        assert proc.returncode == 2, argv
        assert proc.stderr.startswith("nanostage: error:"), proc.stderr
        assert "Traceback" not in proc.stderr


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(
            st.sampled_from(
                ["simulate", "friction-tour", "--out", "--bogus", "-x", "", "--version=3", "nan"]
            ),
            st.text(max_size=8),
        ),
        max_size=5,
    )
)
def test_generated_argv_parse_or_fail_cleanly(argv):
    # the parser either accepts argv or raises UsageError (mapped to exit 2); never another error
    parser = build_parser()
    try:
        parser.parse_args(argv)
    except UsageError:
        pass
    except SystemExit as exc:  # --help, --version: argparse's own clean exits
        assert exc.code == 0


SIM_KEYS = {
    "nrmse_percent",
    "rms_error_nm",
    "peak_error_nm",
    "stable",
    "observer",
    "trajectory",
    "seed",
}


def test_simulate_defaults_write_summary_trace_and_figure(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", "--duration-s", "2", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert SIM_KEYS <= set(summary)
    assert summary["trajectory"] == "sine" and summary["amplitude_nm"] == 2000.0
    assert summary["frequency_hz"] == 0.5 and summary["observer"] == "kalman"
    assert summary["stable"] is True and summary["nrmse_percent"] > 0
    header = (out / "trace.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,reference_m,position_m")
    assert (out / "tracking.png").stat().st_size > 10_000


def test_simulate_linear_without_observer(tmp_path):
    out = tmp_path / "lin"
    argv = [
        "simulate",
        "--trajectory",
        "linear",
        "--distance-nm",
        "2000",
        "--dwell-s",
        "0.1",
        "--observer",
        "none",
        "--seed",
        "4",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trajectory"] == "linear" and summary["seed"] == 4
    assert summary["observer"] == "none" and summary["return_trip"] is True


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (["--amplitude-nm", "-3"], "--amplitude-nm"),
        (["--frequency-hz", "abc"], "--frequency-hz"),
        (["--seed", "1.5"], "--seed"),
        (["--observer", "magic"], "--observer"),
        (["--duration-s", "nan"], "--duration-s"),
        (["--trajectory", "linear", "--distance-nm", "0"], "--distance-nm"),
        (["--trajectory", "linear", "--duration-s", "1"], "--duration-s"),
        (["--stage", "/no/such/file.toml"], "--stage"),
    ],
)
def test_simulate_bad_input_exits_2_and_writes_nothing(tmp_path, argv, option):
    out = tmp_path / "never"
    proc = _run("simulate", *argv, "--out", str(out))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and option in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_simulate_refuses_a_bad_stage_toml(tmp_path):
    bad = tmp_path / "stage.toml"
    bad.write_text("mass = -1.0\nflavour = 2\n")
    out = tmp_path / "never"
    proc = _run("simulate", "--stage", str(bad), "--out", str(out))
    assert proc.returncode == 2
    assert "unknown key(s) flavour" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1.0, max_value=0.3).map(repr),
    st.integers(min_value=-5, max_value=5).map(str),
    st.text(max_size=6),
    st.sampled_from(["sine", "linear", "none", "kalman", "kalman-adaptive", "csv"]),
)
_OPTIONS = st.sampled_from(
    [
        "--amplitude-nm",
        "--frequency-hz",
        "--distance-nm",
        "--max-velocity-nm-s",
        "--seed",
        "--observer",
        "--trajectory",
        "--bandwidth-hz",
        "--dwell-s",
        "--trace-format",
    ]
)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(_OPTIONS, _VALUES), max_size=3), st.floats(0.01, 0.2))
def test_generated_simulate_options_never_raise(tmp_path_factory, pairs, duration):
    # runs (exit 0) or refuses in one line (exit 2); no exception reaches the user
    out = tmp_path_factory.mktemp("gen") / "o"
    argv = ["simulate", "--duration-s", repr(duration), "--out", str(out)]
    for option, value in pairs:
        argv += [option, value]
    code = main(argv)
    assert code in (0, 2)
    if code == 2:
        assert not out.exists()


def test_simulate_parquet_trace(tmp_path):
    import pandas as pd

    out = tmp_path / "pq"
    argv = ["simulate", "--duration-s", "0.2", "--trace-format", "parquet", "--out", str(out)]
    assert main(argv) == 0
    frame = pd.read_parquet(out / "trace.parquet")
    assert list(frame.columns)[:2] == ["t_s", "reference_m"] and len(frame) > 1000


def test_simulate_plant_differs_from_the_nominal_stage(tmp_path):
    # --stage is what the controller is designed on, --plant what is simulated
    import dataclasses

    from nanostage import Stage

    nominal = Stage.default()
    plant = dataclasses.replace(nominal, force_constant=1.2 * nominal.force_constant)
    plant.to_toml(tmp_path / "plant.toml")
    base = ["simulate", "--duration-s", "0.5", "--observer", "kalman"]
    assert main([*base, "--out", str(tmp_path / "same")]) == 0
    assert main([*base, "--plant", str(tmp_path / "plant.toml"), "--out", str(tmp_path / "p")]) == 0
    same = json.loads((tmp_path / "same" / "summary.json").read_text())
    other = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert same["plant"] == same["stage"] == other["stage"]
    assert other["plant"]["force_constant"] == pytest.approx(1.2 * nominal.force_constant)
    # the controller is the nominal one in both runs; the plant's response differs
    assert other["controller"] == same["controller"]
    assert other["rms_error_nm"] != same["rms_error_nm"]


def test_simulate_plant_at_another_control_rate_is_refused(tmp_path):
    import dataclasses

    from nanostage import Stage

    plant = dataclasses.replace(Stage.default(), control_rate=5_000.0)
    plant.to_toml(tmp_path / "plant.toml")
    out = tmp_path / "out"
    proc = _run("simulate", "--plant", str(tmp_path / "plant.toml"), "--out", str(out))
    assert proc.returncode == 2 and "--plant control_rate" in proc.stderr
    assert proc.stderr.count("\n") == 1 and not out.exists()


# -- help: every option of every subcommand documented, with its default ------------------
def _subcommands():
    import argparse

    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return parser, sub.choices


def test_every_option_of_every_subcommand_has_help_with_its_default():
    """House rule (docs: README "Command line"): each option has help text, and its
    ``--help`` line shows the default (argparse's own rendering, ``format_help``), so a
    subcommand added later is held to it as well."""
    import argparse

    _, commands = _subcommands()
    assert {"simulate", "reproduce", "identify"} <= set(commands)
    for name, parser in commands.items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction | argparse._VersionAction):
                continue
            label = f"{name} {'/'.join(action.option_strings) or action.dest}"
            assert action.help and action.help.strip(), f"{label}: no help text"
            if not action.option_strings or action.required:
                continue  # positional or required: no default to show
            shown = formatter._expand_help(action) if action.help else ""
            assert "default" in shown.lower(), f"{label}: help shows no default: {shown!r}"


def test_every_subcommand_has_a_description_and_an_example():
    parser, commands = _subcommands()
    assert "developer" not in (parser.description or "")
    assert parser.description and not parser.description.startswith("The ``nanostage``")
    for name, sub in commands.items():
        assert sub.description and len(sub.description) > 60, name
        assert sub.epilog and f"nanostage {name}" in sub.epilog, name
        text = sub.format_help()
        assert "examples:" in text and "(default:" in text, name


def test_help_shows_defaults_in_plain_numbers(capsys):
    # argparse would print 10000000.0 for the float default 1e7
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "(default: 10000000)" in out and "(default: kalman)" in out
    assert "(default: nanostage-output)" in out


# -- terminal output ----------------------------------------------------------------------
def test_progress_prints_flushed_lines_when_not_on_a_terminal():
    import io

    from nanostage.cli._common import Progress

    bar = Progress(5, "reproduce")
    stream = io.StringIO()  # not a terminal, as a pipe or a log file
    bar.stream, bar.enabled = stream, stream.isatty()
    bar.LINE_INTERVAL_S = 0.0
    for i in range(5):
        bar.step(f"run {i}")
    lines = stream.getvalue().splitlines()
    assert lines == [f"reproduce {i + 1}/5: run {i}" for i in range(5)]
    # throttled to one a second, the last step still prints
    slow = Progress(100, "x")
    slow.stream = io.StringIO()
    slow.enabled = False
    for _ in range(100):
        slow.step()
    printed = slow.stream.getvalue().splitlines()
    assert printed[0] == "x 1/100: " and printed[-1] == "x 100/100: " and len(printed) < 100


def test_simulate_prints_words_and_significant_digits(tmp_path, capsys):
    # a linear move's NRMSE is ~1e-4 %: "0.000 %" would hide it (NRMSE: paper eq. 8)
    out = tmp_path / "lin"
    argv = ["simulate", "--trajectory", "linear", "--distance-nm", "2e5", "--dwell-s", "0.05"]
    assert main([*argv, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert f"NRMSE {summary['nrmse_percent']:.3g} %" in text
    assert "stable yes" in text and "stable True" not in text
    assert "0.000 %" not in text


def test_simulation_result_repr_is_a_summary():
    # like python-control's TimeResponseData: names and verdicts, no array dumps
    from nanostage import PID, Stage, simulate, sine

    stage = Stage.default()
    res = simulate(stage, sine(2e-6, 0.5, 0.1, stage.control_rate), PID.for_stage(stage, 80))
    text = repr(res)
    assert text.startswith("SimulationResult(625 samples") and "stable" in text
    assert f"NRMSE {res.nrmse(0.0):.3g} %" in text
    assert "friction_estimate" in text and "array(" not in text and "[" not in text
    assert len(text) < 400


@pytest.mark.parametrize("name", ["analyze", "compare", "sweep", "export-c"])
def test_readme_usage_lines_name_the_real_options(name):
    """README.md's command list against argparse: each of these usage entries names
    every option of the subcommand's parser and no other (``nanostage CMD --help``)."""
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = readme.split("## Command line", 1)[1].split("```", 2)[1]
    entry, inside = [], False
    for line in block.splitlines():
        if line.startswith("nanostage "):
            inside = line.startswith(f"nanostage {name} ")
        if inside:
            entry.append(line)
    assert entry, f"README.md has no usage line for nanostage {name}"
    written = set(re.findall(r"--[a-z][a-z0-9-]*", "\n".join(entry)))
    _, commands = _subcommands()
    real = {
        s
        for action in commands[name]._actions
        for s in action.option_strings
        if s.startswith("--") and s != "--help"
    }
    assert written == real, f"README only {written - real}, missing {real - written}"
