"""Measured logs (nanostage.io.load_log, Log): formats, units, and errors naming the row.

Expected values are the numbers written into the test files, converted by the declared
unit (1 nm = 1e-9 m, 1 ms = 1e-3 s, 1 mN = 1e-3 N) or the declared gain.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import scipy.io

from nanostage.io import Log, load_log
from nanostage.io.logs import MIN_SAMPLES


def write_csv(path, header, rows):
    lines = [",".join(header)] + [",".join(str(v) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def grid(n=MIN_SAMPLES, dt=1e-3):
    t = np.arange(n) * dt
    return t, 1e-6 * np.arange(n) ** 2, 0.5 + 0.1 * np.arange(n)


def test_csv_defaults_and_si_arrays(tmp_path):
    t, x, f = grid()
    path = write_csv(tmp_path / "log.csv", ["t", "position", "force"], zip(t, x, f, strict=True))
    log = load_log(path)
    assert log.input_kind == "force" and log.current is None and log.reference is None
    assert log.period == pytest.approx(1e-3, rel=1e-12)
    assert np.allclose(log.position, x, rtol=1e-15) and np.allclose(log.force, f, rtol=1e-15)
    assert log.n_samples == MIN_SAMPLES and "log.csv" in log.source


def test_csv_units_gain_reference_and_custom_columns(tmp_path):
    t, x, f = grid()
    rows = zip(t * 1e3, x * 1e9, x * 1e9 + 5, f, strict=True)
    path = write_csv(tmp_path / "log.csv", ["time_ms", "pos_nm", "ref_nm", "cmd_v"], rows)
    log = load_log(
        path,
        time_column="time_ms",
        position_column="pos_nm",
        force_column="cmd_v",
        reference_column="ref_nm",
        time_unit="ms",
        position_unit="nm",
        force_unit="mN",
        force_scale=35.15,
    )
    assert log.period == pytest.approx(1e-3, rel=1e-12)
    assert np.allclose(log.position, x, rtol=1e-12, atol=1e-21)
    assert np.allclose(log.reference, x + 5e-9, rtol=1e-12)
    # force = column * gain * unit: 35.15 N/V per mN-unit volt
    assert np.allclose(log.force, f * 35.15 * 1e-3, rtol=1e-12)


def test_csv_current_column_found_by_default_and_semicolons(tmp_path):
    t, x, f = grid()
    path = tmp_path / "log.txt"
    path.write_text(
        "# comment line\nt;position;current\n"
        + "".join(f"{a};{b};{c}\n" for a, b, c in zip(t, x, f, strict=True))
    )
    log = load_log(path, current_unit="mA")
    assert log.input_kind == "current"
    assert np.allclose(log.current, f * 1e-3, rtol=1e-12)
    assert np.array_equal(log.drive, log.current)


def test_mat_variables_are_columns_and_a_scalar_is_the_gain(tmp_path):
    t, x, f = grid(50)
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, {"t": t[:, None], "qm": x[:, None], "vir": f[None, :], "gtau": 35.15})
    log = load_log(path, position_column="qm", force_column="vir", force_scale="gtau")
    assert np.allclose(log.force, 35.15 * f, rtol=1e-12)
    with pytest.raises(ValueError, match=r"'gain' is neither .* \(scalars: gtau\)"):
        load_log(path, position_column="qm", force_column="vir", force_scale="gain")


ROW2 = r"row 2 \(line 3\)"


@pytest.mark.parametrize(
    ("rows", "pattern"),
    [
        ([[0, 0, 1], [0.001, "nan", 1], [0.002, 0, 1]], "NaN in column 'position' at " + ROW2),
        ([[0, 0, 1], [0.001, 0, ""], [0.002, 0, 1]], "NaN in column 'force' at " + ROW2),
        ([[0, 0, 1], [0.001, "abc", 1]], "column 'position' " + ROW2 + " is not a number"),
        ([[0, 0, 1], [0.001, 0], [0.002, 0, 1]], ROW2 + " has 2 fields, the header has 3"),
        ([[0, 0, 1], [0.002, 0, 1], [0.001, 0, 1]], r"time is not increasing at row 3 \(line 4\)"),
        (
            [[0, 0, 1], [0.001, 0, 1], [0.002, 0, 1], [0.0035, 0, 1], [0.0045, 0, 1]],
            r"irregular sample time at row 4 \(line 5\)",
        ),
    ],
)
def test_csv_errors_name_column_and_row(tmp_path, rows, pattern):
    # padded to the minimum length with regular rows after the bad ones
    dt = 1e-3
    last = float(rows[-1][0])
    rows = rows + [[last + dt * k, 0, 1] for k in range(1, MIN_SAMPLES - len(rows) + 1)]
    path = write_csv(tmp_path / "bad.csv", ["t", "position", "force"], rows)
    with pytest.raises(ValueError, match=pattern):
        load_log(path)


def test_unknown_column_lists_the_available_ones(tmp_path):
    t, x, f = grid()
    path = write_csv(tmp_path / "log.csv", ["t", "x", "force"], zip(t, x, f, strict=True))
    with pytest.raises(
        ValueError, match=r"no column 'position' for position \(columns: t, x, force\)"
    ):
        load_log(path)
    with pytest.raises(ValueError, match=r"no 'force' or 'current' column"):
        load_log(write_csv(tmp_path / "b.csv", ["t", "position"], zip(t, x, strict=True)))


def test_mismatched_lengths_in_mat(tmp_path):
    t, x, f = grid(20)
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, {"t": t, "position": x[:-1], "force": f})
    with pytest.raises(ValueError, match=r"column 'position' has 19 samples, 't' has 20"):
        load_log(path)


def test_jitter_within_tolerance_is_accepted_like_emps(tmp_path):
    # EMPS time stamps deviate from 1 ms by up to 2.4e-5 of a step (single precision)
    t, x, f = grid(100)
    t = t + 2e-8 * np.sin(np.arange(100))
    path = write_csv(tmp_path / "log.csv", ["t", "position", "force"], zip(t, x, f, strict=True))
    assert load_log(path).period == pytest.approx(1e-3, rel=1e-6)
    with pytest.raises(ValueError, match="irregular sample time"):
        load_log(path, time_tolerance=1e-6)


def test_bad_options(tmp_path):
    t, x, f = grid()
    path = write_csv(tmp_path / "log.csv", ["t", "position", "force"], zip(t, x, f, strict=True))
    with pytest.raises(ValueError, match="position unit must be one of m, mm, um, nm"):
        load_log(path, position_unit="inch")
    with pytest.raises(ValueError, match="not both"):
        load_log(path, force_column="force", current_column="force")
    with pytest.raises(ValueError, match="cannot tell the format"):
        load_log(tmp_path / "log.xlsx")
    with pytest.raises(ValueError, match="no such file"):
        load_log(tmp_path / "missing.csv")
    with pytest.raises(ValueError, match=r"force_scale \(--force-scale\) 0.0 must be a drive gain"):
        load_log(path, force_scale=0.0)


@pytest.mark.skipif(importlib.util.find_spec("pyarrow") is None, reason="pyarrow not installed")
def test_parquet_round_trip(tmp_path):
    import pandas as pd

    t, x, f = grid(30)
    pd.DataFrame({"t": t, "position": x, "force": f}).to_parquet(tmp_path / "log.parquet")
    log = load_log(tmp_path / "log.parquet")
    assert np.allclose(log.force, f)


def test_parquet_without_pyarrow_says_what_to_install(tmp_path, monkeypatch):
    # as on a machine without the [parquet] extra: importing pyarrow fails
    import sys

    for name in [m for m in sys.modules if m == "pyarrow" or m.startswith("pyarrow.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    path = tmp_path / "log.parquet"
    path.write_bytes(b"PAR1")
    with pytest.raises(ValueError, match=r"Parquet needs pandas with pyarrow"):
        load_log(path)


def test_log_invariants_split_and_segment():
    t, x, f = grid(11)
    log = Log(time=t, position=x, force=f)
    a, b = log.split(0.5)
    assert a.n_samples + b.n_samples == 11
    assert np.array_equal(np.concatenate([a.position, b.position]), x)
    assert b.time[0] > a.time[-1]
    with pytest.raises(ValueError, match="exactly one of force and current"):
        Log(time=t, position=x)
    with pytest.raises(ValueError, match="position has 10 samples, time has 11"):
        Log(time=t, position=x[:-1], force=f)
    with pytest.raises(ValueError, match="strictly increasing"):
        Log(time=t[::-1], position=x, force=f)
    assert not log.position.flags.writeable


def test_emps_log(data_dir):
    path = data_dir / "emps" / "DATA_EMPS.mat"
    if not path.is_file():
        pytest.skip(f"EMPS data not found at {path}")
    log = load_log(
        path, position_column="qm", force_column="vir", reference_column="qg", force_scale="gtau"
    )
    raw = scipy.io.loadmat(path)
    assert log.n_samples == 24841
    assert log.period == pytest.approx(1e-3, rel=1e-9)
    # README: tau = gtau * vir, gtau = 35.15 N/V
    assert np.allclose(log.force, raw["gtau"].item() * raw["vir"].ravel(), rtol=1e-15)
    assert raw["gtau"].item() == pytest.approx(35.15, rel=1e-4)
