"""Fuzzing ``nanostage estimate`` and ``nanostage identify`` with generated log files and options.

Each example writes one log file (CSV, Parquet or MATLAB, of the wrong type, shape, values,
encoding or size, or a well-formed one with magnitudes at and beyond the physical ranges of
``nanostage.io.logs``) and runs ``nanostage.cli.main`` in-process with a generated option
set. The house rules are the oracle (README, ``nanostage.cli``): exit 0 or 2, never a
traceback or an exception out of ``main``, no warning of any kind; on exit 2 exactly one
line on standard error and nothing written (no output folder, no ``.NAME.staging.*`` left
beside it); on exit 0 the output folder exists and standard error holds at most the one
plausibility warning line.

200 examples (100 per command). Small logs (at most 80 rows) and a mix in which most inputs
are bad keep a run near a minute on two shared cores: a successful ``identify`` costs about
2 s (its six figures), a refused one a few milliseconds. ``derandomize=True``: the same
examples on every run, so the time and the outcome are reproducible.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import tempfile
import traceback
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.io
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from nanostage.cli import main

# magnitudes around the ranges of nanostage.io.logs: period [1e-7, 1] s, |position| <= 10 m,
# |force| <= 5e3 N, |current| <= 1e3 A, |t| <= 1e10 s, at least 16 rows
PERIODS = [1e-9, 1e-7, 1e-3, 1e-3, 1e-3, 0.02, 1.0, 3.0]
POSITION_AMPLITUDES = [0.0, 1e-300, 1e-12, 1e-6, 1e-3, 1e-3, 1e-2, 10.0, 11.0, 1e6, 1e300]
FORCE_AMPLITUDES = [0.0, 1e-300, 1e-6, 1.0, 1.0, 50.0, 5e3, 6e3, 1e305]
ROWS = [0, 1, 3, 15, 16, 17, 40, 80]
CORRUPTIONS = [
    None,
    None,
    None,
    None,
    "nan",
    "inf",
    "text",
    "duplicate_time",
    "reverse_time",
    "jitter",
    "missing_column",
    "short_column",
    "integers",
    "booleans",
    "matrix",
]


# inside the ranges, extremes included: these logs must run or be refused for their content
SANE_PERIODS = [1e-7, 1e-3, 1e-3, 1.0]
SANE_POSITIONS = [0.0, 1e-300, 1e-9, 1e-3, 1e-3, 10.0]
SANE_FORCES = [0.0, 1e-300, 1e-3, 2.0, 2.0, 1e3]


@st.composite
def physics_logs(draw, kind: str):
    """A log of a sine motion with friction, perhaps corrupted: (table, drive column).

    ``kind``: ``good`` (a mass with Coulomb and viscous friction on a well-sampled sine),
    ``sane`` (within the physical ranges, extremes included, not corrupted) or ``physics``
    (anything, corrupted)."""
    sane = kind in ("good", "sane")
    n = draw(st.sampled_from([40, 80] if kind == "good" else [16, 40, 80] if sane else ROWS))
    period = draw(st.sampled_from(SANE_PERIODS if sane else PERIODS))
    t0 = draw(st.sampled_from([0.0, 0.0, 1.7e9, -5.0] if sane else [0.0, 1.7e9, -5.0, 1e12]))
    x_amp = draw(st.sampled_from(SANE_POSITIONS if sane else POSITION_AMPLITUDES))
    f_amp = draw(st.sampled_from(SANE_FORCES if sane else FORCE_AMPLITUDES))
    cycles = draw(st.sampled_from([2.0] if kind == "good" else [0.5, 2.0, 7.0]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    t = t0 + k * period
    phase = 2 * np.pi * cycles * k / max(n, 1)
    if kind == "good":
        x_amp = draw(st.sampled_from([1e-6, 1e-3, 5.0]))
        f_amp = draw(st.sampled_from([1e-2, 2.0, 2e3]))
    x = x_amp * np.sin(phase)
    if kind != "good" and draw(st.booleans()):  # encoder quantisation: a tenth of the amplitude
        q = x_amp / 10 or 1.0
        x = np.round(x / q) * q
    v = np.cos(phase)
    # inertia, Coulomb and viscous friction of similar size, 1 % noise
    force = f_amp * (0.5 * np.sign(v) + 0.2 * v - np.sin(phase) + 0.01 * rng.standard_normal(n))
    drive = draw(st.sampled_from(["force"] if sane else ["force", "force", "current"]))
    table: dict[str, object] = {"t": t, "position": x, drive: force}
    if draw(st.booleans()):
        table["reference"] = 0.999 * x
    corruption = None if sane else draw(st.sampled_from(CORRUPTIONS))
    if n and corruption:
        i = draw(st.integers(0, n - 1))
        col = draw(st.sampled_from(list(table)))
        arr = np.array(table[col], dtype=float)
        if corruption == "nan":
            arr[i] = np.nan
        elif corruption == "inf":
            arr[i] = -np.inf
        elif corruption == "text":
            arr = arr.astype(object)
            arr[i] = "1,5 mm"
        elif corruption == "duplicate_time" and n > 1:
            col, arr = "t", np.array(t)
            arr[max(i, 1)] = arr[max(i, 1) - 1]
        elif corruption == "reverse_time":
            col, arr = "t", np.array(t)[::-1]
        elif corruption == "jitter":
            col, arr = "t", t + 0.3 * period * rng.standard_normal(n)
        elif corruption == "missing_column":
            table.pop(col)
            arr = None
        elif corruption == "short_column":
            arr = arr[:-1]
        elif corruption == "integers":
            arr = np.round(arr * 1e3).astype(np.int64) if np.all(np.isfinite(arr)) else arr
        elif corruption == "booleans":
            arr = arr > 0
        elif corruption == "matrix":
            arr = np.tile(arr, (2, 1))
        if arr is not None:
            table[col] = arr
    return table, drive


def _write_csv(path: Path, table: dict, draw, sane: bool = False) -> None:
    delimiter = draw(st.sampled_from([",", ",", ";", "\t", " "]))
    encodings = ["utf-8", "utf-8-sig"] + ([] if sane else ["utf-16", "latin-1"])
    encoding = draw(st.sampled_from(encodings))
    header = list(table)
    if encoding == "latin-1":
        header = [*header, "température"]
    lines = [delimiter.join(header)]
    cols = [np.ravel(np.asarray(table[h], dtype=object)) for h in table]
    rows = max((c.size for c in cols), default=0)
    for r in range(rows):
        cells = [
            repr(float(c[r])) if isinstance(c[r], float | np.floating) else str(c[r])
            for c in cols
            if r < c.size
        ]
        if encoding == "latin-1":
            cells.append("1.0")
        lines.append(delimiter.join(cells))
    path.write_bytes(("\n".join(lines) + "\n").encode(encoding))


def _write_parquet(path: Path, table: dict) -> None:
    cols = {k: np.ravel(np.asarray(v)) for k, v in table.items()}
    size = min((c.size for c in cols.values()), default=0)
    # a frame needs equal lengths: a short column is padded with a missing value instead
    frame = pd.DataFrame(
        {
            k: pd.Series(list(c[:size]) + [None] * (size - c.size) if c.size < size else c[:size])
            for k, c in cols.items()
        }
    )
    frame.to_parquet(path)


def _write_mat(path: Path, table: dict) -> None:
    out = {}
    for k, v in table.items():
        arr = np.asarray(v)
        out[k] = arr.astype(str) if arr.dtype == object else arr
    scipy.io.savemat(path, {**out, "gtau": 35.15, "label": "run 3"})


RAW = ["bytes", "text", "empty", "truncated"]


@st.composite
def log_files(draw, folder: Path, kinds: list[str]):
    """Write one generated log file of one of ``kinds`` into ``folder``; return its path."""
    kind = draw(st.sampled_from(kinds))
    fmt = draw(st.sampled_from(["csv", "csv", "parquet", "mat"]))
    sane = kind in ("good", "sane")
    wrong = [] if sane else [".csv", ".mat", ".parquet", ".xlsx"]
    suffix = draw(st.sampled_from([f".{fmt}"] * 6 + wrong))
    path = folder / f"log{suffix}"
    if kind == "bytes":
        path.write_bytes(draw(st.binary(min_size=1, max_size=300)))
    elif kind == "text":
        path.write_text(draw(st.text(max_size=200)), encoding="utf-8")
    elif kind == "empty":
        path.write_bytes(b"")
    else:
        table, _ = draw(physics_logs(kind))
        if fmt == "csv":
            _write_csv(path, table, draw, sane)
        elif fmt == "parquet":
            try:
                _write_parquet(path, table)
            except Exception:  # a column pyarrow cannot store: write it as text instead
                _write_csv(path, table, draw)
        else:
            try:
                _write_mat(path, table)
            except Exception:
                _write_csv(path, table, draw)
        if kind == "truncated":
            data = path.read_bytes()
            path.write_bytes(data[: draw(st.integers(0, max(len(data) - 1, 0)))])
    return path


COMMON_OPTIONS = {
    "--time-tolerance": ["0.5", "1", "-0.1", "1e-9", "nan"],
    "--force-scale": ["35.15", "-2", "0", "gtau", "label", "1e7", "-inf", "x y"],
    "--position-unit": ["nm", "mm", "inch"],
    "--time-unit": ["ms", "us"],
    "--format": ["csv", "mat", "parquet", "xlsx"],
    "--force-column": ["force", "current", "nope"],
    "--current-column": ["current", "force"],
    "--force-constant": ["2", "-1", "1e-7", "1e300"],
    "--reference-column": ["reference", "t"],
}
ESTIMATE_OPTIONS = {**COMMON_OPTIONS, "--observer-config": ["<garbage>", "<missing>"]}
IDENTIFY_OPTIONS = {
    **COMMON_OPTIONS,
    "--cutoff-hz": ["10", "1e6", "-5", "0"],
    "--velocity-threshold": ["0", "1e-3", "1e3", "-1e-3"],
    "--decimate": ["1", "3", "101", "-2"],
    "--validate-split": ["0.5", "0.01", "1", "-inf"],
    "--model": ["lugre", "gms", "dahl"],
    "--validate": ["<log>", "<garbage>"],
}


def _options(draw, table: dict, folder: Path, log: Path) -> list[str]:
    argv: list[str] = []
    # none in half of the runs, else a few: most runs then get past the options to the log
    size = draw(st.sampled_from([0, 0, 1, 2, 3]))
    for name in draw(
        st.lists(st.sampled_from(sorted(table)), min_size=size, max_size=size, unique=True)
    ):
        value = draw(st.sampled_from(table[name]))
        if value == "<garbage>":
            value = str(folder / "garbage.toml")
            Path(value).write_text("[observer\nQ = 3\n")
        elif value == "<missing>":
            value = str(folder / "missing.toml")
        elif value == "<log>":
            value = str(log)
        argv += [name, value]
    return argv


def _run(argv: list[str]) -> tuple[object, str, str, list[str]]:
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                rc: object = main(argv)
        except BaseException:  # the oracle: nothing may escape main
            rc = "exception:\n" + traceback.format_exc()
    return (
        rc,
        out.getvalue(),
        err.getvalue(),
        [f"{w.category.__name__}: {w.message}" for w in caught],
    )


def _check(argv: list[str], out_dir: Path) -> None:
    rc, stdout, stderr, caught = _run(argv)
    with contextlib.suppress(Exception):  # outcome statistics (--hypothesis-show-statistics)
        event(f"exit {rc}: " + stderr.partition("error: ")[2][:60])
    context = f"argv={argv}\nrc={rc}\nstderr={stderr!r}\nwarnings={caught}"
    assert rc in (0, 2), context
    assert "Traceback" not in stderr and "Traceback" not in stdout, context
    assert not caught, context
    leftovers = list(out_dir.parent.glob(f".{out_dir.name}.staging.*"))
    assert not leftovers, context
    # progress lines ("identify: LuGre fit") name the command; messages name the program
    progress = [x for x in stderr.splitlines() if not x.startswith("nanostage: ")]
    assert all(x.startswith(f"{argv[0]}: ") for x in progress), context
    lines = [x for x in stderr.splitlines() if x.startswith("nanostage: ")]
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith("nanostage: error: "), context
        assert stderr.endswith("\n"), context
        assert not out_dir.exists(), context
    else:
        assert out_dir.is_dir(), context
        assert len(lines) <= 1 and all(x.startswith("nanostage: warning: ") for x in lines), context


def _fuzz(data, command: str, options: dict, required: list[str], kinds: list[str]) -> None:
    folder = Path(tempfile.mkdtemp(prefix="nanostage-fuzz-"))
    try:
        log = data.draw(log_files(folder, kinds), label="log")
        out_dir = folder / "out"
        argv = [command, str(log), *required, *_options(data.draw, options, folder, log)]
        argv += ["--out", str(out_dir)]
        _check(argv, out_dir)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


FUZZ = settings(
    max_examples=50,  # the suite's time budget: a success costs 1-2 s of figures
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@FUZZ
@given(data=st.data(), mass=st.sampled_from(["2"] * 6 + ["1e-6", "1e6", "0", "-1e5", "-inf"]))
def test_fuzz_estimate(data, mass):
    # a success costs about 1 s (three figures), a refusal milliseconds: one run in ten
    # succeeds (the numerics inside the ranges are swept without figures in
    # test_log_numerics.py)
    kinds = ["good"] * 2 + ["sane"] + ["physics"] * 7 + RAW
    _fuzz(data, "estimate", ESTIMATE_OPTIONS, ["--mass", mass], kinds)


@FUZZ
@given(data=st.data())
def test_fuzz_identify(data):
    # a success costs about 2 s (six figures, four fits): one run in fifteen succeeds
    kinds = ["good"] * 3 + ["sane"] + ["physics"] * 8 + RAW
    _fuzz(data, "identify", IDENTIFY_OPTIONS, [], kinds)


def test_a_folder_as_log_is_refused_in_one_line(tmp_path):
    (tmp_path / "log.csv").mkdir()
    for argv in (
        ["estimate", str(tmp_path / "log.csv"), "--mass", "2"],
        ["identify", str(tmp_path / "log.csv")],
    ):
        _check([*argv, "--out", str(tmp_path / "out")], tmp_path / "out")
