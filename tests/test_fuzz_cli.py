"""Fuzzing every simulating subcommand (simulate, reproduce, tune, friction-tour) with
generated command lines and generated TOML files of wrong types, shapes and values.

For each command line, run in this process through ``nanostage.cli.main``: no exception
escapes (a traceback), the exit status is 0 or 2, a failure prints exactly one line
``nanostage: error: ...`` and leaves no output folder and no staging folder behind.
1060 command lines in all (the logs of estimate and identify are fuzzed in
test_fuzz_logs.py). Runs that would succeed are kept short (simulate up to 0.05 s of
simulated time); reproduce and tune get at least one bad input each, so the suite stays
quick.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import tempfile
from pathlib import Path

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nanostage import Stage
from nanostage.cli import main
from nanostage.friction import FrictionModel

BAD_TEXT = st.sampled_from(
    ["nan", "inf", "-inf", "1e400", "-1", "0", "abc", "", "1e-400", "0x10", "1,5", "--", "-"]
)
# values each option must refuse (0 and 1e-400 are legal seeds: 1e-400 reads as 0)
_BAD_INTEGER = st.sampled_from(["nan", "inf", "-inf", "-1", "abc", "", "1.5", "1e400", "--"])
BAD_VALUES = {
    "--bandwidth-hz": st.sampled_from(["nan", "inf", "-inf", "-1", "0", "abc", "", "1e400"]),
    "--seed": st.one_of(_BAD_INTEGER, st.just(str(2**32))),
    "--workers": st.one_of(_BAD_INTEGER, st.sampled_from(["0", "65"])),
    "--budget": st.one_of(_BAD_INTEGER, st.sampled_from(["0", "10001"])),
    "--trajectories": st.sampled_from(["", ",", "sine", "grid", "linear,bogus", "LINEAR"]),
}
STAGE_FIELDS = [f.name for f in dataclasses.fields(Stage) if f.name != "friction"]
MODELS = FrictionModel.registered()
ANY_TOML = st.recursive(
    st.one_of(
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(2**63), 2**63 - 1),
        st.booleans(),
        st.text(max_size=6),
    ),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=6,
)


def _num(low: float, high: float) -> st.SearchStrategy[str]:
    return st.floats(low, high, allow_nan=False).map(repr)


SIMULATE_OPTIONS = {
    "--trajectory": st.sampled_from(["sine", "linear"]),
    "--amplitude-nm": _num(1e-3, 1e4),
    "--frequency-hz": _num(1.0, 100.0),
    "--distance-nm": _num(-1e4, 1e4),
    "--max-velocity-nm-s": _num(1e4, 1e6),
    "--max-acceleration-nm-s2": _num(1e5, 1e8),
    "--max-jerk-nm-s3": _num(1e7, 1e11),
    "--dwell-s": _num(0.0, 0.01),
    "--observer": st.sampled_from(["none", "kalman", "kalman-adaptive"]),
    "--bandwidth-hz": _num(10.0, 300.0),
    "--seed": st.integers(0, 2**32 - 1).map(str),
    "--trace-format": st.just("csv"),
}


def _stage_toml(draw, bad: bool) -> str:
    """A stage file: some fields legal, some generated freely; one bad entry if ``bad``."""
    legal = {
        "mass": st.floats(1.0, 50.0),
        "force_constant": st.floats(1.0, 50.0),
        "sensor_noise": st.floats(0.0, 1e-9),
        "measurement_delay": st.integers(0, 3),
        "substeps": st.integers(1, 3),
        "dac_bits": st.integers(0, 20),
    }
    data: dict = {}
    for name in draw(st.lists(st.sampled_from(sorted(legal)), unique=True, max_size=4)):
        data[name] = draw(legal[name])
    if bad:
        kind = draw(st.sampled_from(["field", "unknown", "friction", "syntax"]))
        if kind == "syntax":
            return tomli_w.dumps(data) + draw(st.sampled_from(["mass = \n", "[x\n", "= 1\n"]))
        if kind == "field":
            value = draw(ANY_TOML.filter(lambda v: not isinstance(v, float | int) or True))
            data[draw(st.sampled_from(STAGE_FIELDS))] = value
            if _is_legal_number(value):
                data["mass"] = draw(st.sampled_from(["10", [10], -1.0, 0.0, 1e300, math.nan]))
        elif kind == "unknown":
            data[draw(st.text(min_size=1, max_size=5).filter(lambda k: k not in STAGE_FIELDS))] = 1
        else:
            model = draw(st.one_of(st.sampled_from(sorted(MODELS)), ANY_TOML))
            table = {"model": model}
            if isinstance(model, str) and model in MODELS:
                fields = [f.name for f in dataclasses.fields(MODELS[model]) if f.init]
                for name in draw(st.lists(st.sampled_from(fields), unique=True, max_size=3)):
                    table[name] = draw(ANY_TOML)
                if all(_is_legal_number(v) for k, v in table.items() if k != "model"):
                    # numbers the model may well accept (a Coulomb force of 5.7e153 N is
                    # legal): one field it cannot accept, so the file is bad for sure
                    table[draw(st.sampled_from(fields))] = "x"
            data["friction"] = table
    return tomli_w.dumps(data)


def _is_legal_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _observer_toml(draw) -> str:
    q = draw(st.one_of(st.just([1e-16, 100.0, 1e17, 100.0]), ANY_TOML))
    r = draw(st.one_of(st.just(1e9), ANY_TOML))
    table: dict = {"observer": {"Q": q, "R": r}}
    if draw(st.booleans()):
        table["observer"]["r_schedule"] = draw(
            st.dictionaries(
                st.sampled_from(["kind", "reference_velocity", "exponent", "max_factor", "x"]),
                st.one_of(st.just("velocity-scaled"), ANY_TOML),
                max_size=4,
            )
        )
    return tomli_w.dumps(table)


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(argv)
    return status, err.getvalue()


def _check(argv: list[str], root: Path, out: Path, must_fail: bool) -> None:
    status, err = _run([*argv, "--out", str(out)])
    assert status in (0, 2), (argv, status, err)
    if must_fail:
        assert status == 2, (argv, err)
    if status == 2:
        assert err.startswith("nanostage: error: ") and err.count("\n") == 1, (argv, err)
        assert not out.exists(), argv
    leftovers = [p.name for p in root.iterdir() if ".staging." in p.name]
    assert leftovers == [], (argv, leftovers)


SETTINGS = settings(deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def simulate_argv(draw):
    argv = ["simulate", "--duration-s", draw(_num(0.001, 0.05))]
    for name in draw(st.lists(st.sampled_from(sorted(SIMULATE_OPTIONS)), unique=True)):
        value = draw(
            st.one_of(SIMULATE_OPTIONS[name], BAD_TEXT)
            if draw(st.booleans())
            else SIMULATE_OPTIONS[name]
        )
        argv += [name, value]
    files = {}
    if draw(st.booleans()):
        files["--stage"] = _stage_toml(draw, bad=draw(st.booleans()))
    if draw(st.booleans()):
        files["--observer-config"] = _observer_toml(draw)
    if draw(st.integers(0, 9)) == 0:
        argv += [draw(st.sampled_from(["--bogus", "-x", "--stage", "--plant"]))]
    return argv, files


@st.composite
def study_argv(draw, command: str):
    """reproduce / tune with at least one bad input (a bad file or a bad value)."""
    argv = [command]
    files = {}
    if draw(st.booleans()):
        files["--stage"] = _stage_toml(draw, bad=True)
    else:
        options = ["--bandwidth-hz", "--seed"]
        options += ["--workers"] if command == "reproduce" else ["--budget", "--trajectories"]
        option = draw(st.sampled_from(options))
        argv += [option, draw(BAD_VALUES[option])]
    if command == "reproduce" and draw(st.booleans()):
        files["--observer-config"] = _observer_toml(draw)
    return argv, files


def _with_files(argv, files, root: Path) -> list[str]:
    out = list(argv)
    for option, text in files.items():
        path = root / f"{option.strip('-')}.toml"
        path.write_text(text)
        out += [option, str(path)]
    return out


@settings(SETTINGS, max_examples=300)
@given(case=simulate_argv())
def test_fuzz_simulate(case):
    argv, files = case
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _check(_with_files(argv, files, root), root, root / "out", must_fail=False)


@settings(SETTINGS, max_examples=300)
@given(case=study_argv("reproduce"))
def test_fuzz_reproduce(case):
    argv, files = case
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _check(_with_files(argv, files, root), root, root / "out", must_fail=True)


@settings(SETTINGS, max_examples=300)
@given(case=study_argv("tune"))
def test_fuzz_tune(case):
    argv, files = case
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        _check(_with_files(argv, files, root), root, root / "out", must_fail=True)


@settings(SETTINGS, max_examples=160)
@given(
    extra=st.lists(st.one_of(st.sampled_from(["--bogus", "-x", "--out"]), BAD_TEXT), max_size=2),
    out_kind=st.sampled_from(["new", "file", "user-folder", "empty"]),
)
def test_fuzz_friction_tour(extra, out_kind):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        out = root / "out"
        if out_kind == "file":
            out.write_text("x")
        elif out_kind == "user-folder":
            out.mkdir()
            (out / "mine.txt").write_text("keep")
        elif out_kind == "empty":
            out.mkdir()
        status, err = _run(["friction-tour", *extra, "--out", str(out)])
        assert status in (0, 2), (extra, err)
        if out_kind in ("file", "user-folder"):
            assert status == 2 and err.count("\n") == 1, (extra, err)
        if out_kind == "file":
            assert out.read_text() == "x"
        if out_kind == "user-folder":
            assert sorted(p.name for p in out.iterdir()) == ["mine.txt"]
        assert [p.name for p in root.iterdir() if ".staging." in p.name] == []
