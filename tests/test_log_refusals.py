"""Bad logs and options of ``estimate``/``identify``: exit 2, one line naming what was typed.

Each case is one of the reliability issue's findings. The ranges are those of
``nanostage.io.logs`` (period [1e-7, 1] s, |position| <= 10 m, |force| <= 5e3 N, at least
16 rows); the boundary values themselves are accepted.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pandas as pd
import pytest
import scipy.io

from nanostage.cli import main
from nanostage.io import load_log
from nanostage.io.logs import FORCE_LIMIT, MIN_SAMPLES, PERIOD_RANGE, POSITION_LIMIT


def run(argv):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        rc = main(argv)
    return rc, err.getvalue()


def csv_log(path, n=40, period=1e-3, x_amp=1e-3, f_amp=2.0, t0=0.0):
    k = np.arange(n)
    x = x_amp * np.sin(2 * np.pi * 2 * k / n)
    f = f_amp * np.cos(2 * np.pi * 2 * k / n)
    np.savetxt(
        path, np.column_stack([t0 + k * period, x, f]), delimiter=",",
        header="t,position,force", comments="", fmt="%.17g",
    )  # fmt: skip
    return path


def refused(tmp_path, argv, *needles):
    out = tmp_path / "out"
    rc, err = run([*argv, "--out", str(out)])
    assert rc == 2, err
    assert err.count("\n") == 1 and err.startswith("nanostage: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    assert not out.exists() and not list(tmp_path.glob(".out.staging.*"))
    return err


def both(path, *extra):
    return [["estimate", str(path), "--mass", "2", *extra], ["identify", str(path), *extra]]


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("empty.mat", b"", "empty.mat: not a readable MATLAB file"),
        ("text.mat", b"t,position,force\n0,0,1\n", "text.mat: not a readable MATLAB file"),
        ("cut.parquet", b"PAR1\x00\x01\x02", "cut.parquet: not a readable Parquet file"),
        ("header.csv", b"t,position,force\n", "header.csv: the log has 0 rows"),
        ("binary.csv", bytes(range(256)), "binary.csv: not a text CSV file"),
        ("nul.csv", b"t,position,force\n0,\x00,1\n", "nul.csv: column 'position' row 1"),
        ("latin1.csv", "t,position,force\n0,0,1é\n".encode("latin-1"), "not UTF-8: byte 0xe9"),
    ],
)
def test_unreadable_files(tmp_path, name, content, needle):
    path = tmp_path / name
    path.write_bytes(content)
    for argv in both(path):
        refused(tmp_path, argv, needle)


def test_truncated_parquet(tmp_path):
    good = tmp_path / "good.parquet"
    pd.DataFrame({"t": np.arange(40) * 1e-3, "position": 0.0, "force": 1.0}).to_parquet(good)
    cut = tmp_path / "cut.parquet"
    cut.write_bytes(good.read_bytes()[:-40])
    for argv in both(cut):
        refused(tmp_path, argv, "cut.parquet: not a readable Parquet file")


@pytest.mark.parametrize(
    ("row", "needle"),
    [
        ("0.005,abc,1", "column 'position' row 6 (line 7) is not a number: 'abc'"),
        ("0.005,nan,1", "NaN in column 'position' at row 6 (line 7)"),
        ("0.005,0,-inf", "an infinite value in column 'force' at row 6 (line 7)"),
        ("0.004,0,1", "time is not increasing at row 6 (line 7): column 't' is 0.004 after 0.004"),
        ("0.003,0,1", "time is not increasing at row 6 (line 7)"),
    ],
)
def test_bad_cells_name_column_and_row(tmp_path, row, needle):
    path = csv_log(tmp_path / "log.csv")
    lines = path.read_text().splitlines()
    lines[6] = row
    path.write_text("\n".join(lines) + "\n")
    for argv in both(path):
        refused(tmp_path, argv, "log.csv: " + needle)


def test_missing_column_and_folder(tmp_path):
    path = csv_log(tmp_path / "log.csv")
    for argv in both(path, "--position-column", "qm"):
        refused(tmp_path, argv, "no column 'qm' for position (columns: t, position, force)")
    (tmp_path / "dir.csv").mkdir()
    for argv in both(tmp_path / "dir.csv"):
        refused(tmp_path, argv, "argument LOG:", "dir.csv")


def test_mat_variable_that_is_not_a_column_says_what_it_is(tmp_path):
    path = tmp_path / "run.mat"
    t = np.arange(40) * 1e-3
    scipy.io.savemat(path, {"t": t, "position": np.zeros((3, 40)), "force": np.ones(40)})
    for argv in both(path):
        refused(tmp_path, argv, "'position' (position) is not a numeric column but 3x40 matrix")


def test_one_minimum_of_rows_checked_at_load(tmp_path):
    short = csv_log(tmp_path / "short.csv", n=MIN_SAMPLES - 1)
    for argv in both(short):
        refused(tmp_path, argv, f"short.csv: the log has {MIN_SAMPLES - 1} rows; a log needs at "
                f"least {MIN_SAMPLES}")  # fmt: skip
    assert load_log(csv_log(tmp_path / "ok.csv", n=MIN_SAMPLES)).n_samples == MIN_SAMPLES
    path = csv_log(tmp_path / "log.csv", n=100)
    refused(tmp_path, ["identify", str(path), "--validate-split", "0.1"],
            "--validate-split 0.1 cuts the 100 rows of log.csv into 10 and 90")  # fmt: skip


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"x_amp": 1e300}, "column 'position' at row 2 (line 3): "),
        ({"x_amp": 10.5}, "outside the physical range [-10, 10] m"),
        ({"f_amp": 1e305}, "column 'force' at row 1 (line 2): 1e+305 is outside"),
        ({"f_amp": 5001.0}, "[-5000, 5000] N"),
        ({"period": 1e-8}, "the sample period of column 't' is 1e-08 s"),
        ({"period": 2.0}, "outside the physical range [1e-07, 1] s"),
        ({"t0": 1e11}, "column 't' at row 1 (line 2): 1e+11 is outside"),
    ],
)
def test_values_outside_the_physical_ranges(tmp_path, kwargs, needle):
    path = csv_log(tmp_path / "log.csv", **kwargs)
    for argv in both(path):
        refused(tmp_path, argv, "error: log.csv: ", needle)


def test_the_range_bounds_themselves_are_accepted(tmp_path):
    for period in PERIOD_RANGE:
        log = load_log(csv_log(tmp_path / "log.csv", period=period, x_amp=POSITION_LIMIT,
                               f_amp=FORCE_LIMIT))  # fmt: skip
        assert log.period == pytest.approx(period, rel=1e-9)
        assert np.abs(log.force).max() == FORCE_LIMIT


def test_a_scaled_force_is_judged_in_newtons(tmp_path):
    path = csv_log(tmp_path / "log.csv", f_amp=200.0)
    # 200 V x 35.15 N/V = 7030 N at row 1: the message shows both
    for argv in both(path, "--force-scale", "35.15"):
        refused(tmp_path, argv, "column 'force' at row 1 (line 2): 200 (= 7030 N) is outside")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (
            ["--time-tolerance", "1"],
            "argument --time-tolerance: must be a number in (0, 1), got '1'",
        ),
        (["--time-tolerance", "-inf"], "argument --time-tolerance: must be a number in (0, 1)"),
        (["--force-scale", "0"], "argument --force-scale: must be a drive gain of magnitude"),
        (["--force-scale", "-inf"], "argument --force-scale: must be a drive gain"),
        (["--force-constant", "-1e5"], "argument --force-constant: must be a number in [1e-06"),
        (["--force-scale", "gtau"], "log.csv: force_scale (--force-scale) 'gtau' is neither"),
    ],
)
def test_options_are_named_and_negative_numbers_are_values(tmp_path, extra, needle):
    path = csv_log(tmp_path / "log.csv")
    for argv in both(path, *extra):
        refused(tmp_path, argv, needle)


@pytest.mark.parametrize("value", ["-1e5", "-inf", "-1E-3", "-.5", "nan", "-nan"])
def test_mass_takes_any_number_as_its_value(tmp_path, value):
    path = csv_log(tmp_path / "log.csv")
    refused(tmp_path, ["estimate", str(path), "--mass", value],
            f"argument --mass: must be a number in [1e-06, 1e+06], got '{value}'")  # fmt: skip


def test_a_negative_force_scale_is_a_value_and_inverts_the_force(tmp_path):
    from nanostage.cli import build_parser

    log = str(csv_log(tmp_path / "log.csv"))
    args = build_parser().parse_args(["estimate", log, "--mass", "2", "--force-scale", "-2e0"])
    assert args.force_scale == -2.0
    args = build_parser().parse_args(["identify", log, "--velocity-threshold", "1e-3",
                                      "--force-scale", "-1e1"])  # fmt: skip
    assert args.force_scale == -10.0 and args.velocity_threshold == 1e-3
    force = load_log(log, force_scale=-2.0).force
    assert np.allclose(force, -2.0 * load_log(log).force, rtol=1e-15)
