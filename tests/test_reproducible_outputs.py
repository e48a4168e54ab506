"""Two runs with the same inputs and seed write byte-identical output folders, but for
run.json, the one file that holds what differs (the time of publishing, wall times).
(reproduce: tests/test_reproduce.py::test_python_reproduce_writes_what_the_cli_writes.)"""

from __future__ import annotations

import json
from pathlib import Path

from nanostage.cli import main
from nanostage.io import RUN_FILE


def _files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.name != RUN_FILE}


def _twice(tmp_path: Path, argv: list[str]) -> tuple[dict, dict]:
    a, b = tmp_path / "a", tmp_path / "b"
    assert main([*argv, "--out", str(a)]) == 0
    assert main([*argv, "--out", str(b)]) == 0
    assert (a / RUN_FILE).is_file() and "created_utc" in json.loads((a / RUN_FILE).read_text())
    return _files(a), _files(b)


def test_simulate_twice_writes_the_same_folder(tmp_path):
    a, b = _twice(tmp_path, ["simulate", "--duration-s", "1", "--seed", "3"])
    assert set(a) == {"summary.json", "trace.csv", "tracking.png"} and a == b


def test_friction_tour_twice_writes_the_same_folder(tmp_path):
    a, b = _twice(tmp_path, ["friction-tour"])
    assert a == b and "summary.json" in a


def test_estimate_twice_writes_the_same_folder(tmp_path):
    log = tmp_path / "log"
    assert main(["simulate", "--duration-s", "2", "--out", str(log)]) == 0
    argv = [
        "estimate",
        str(log / "trace.csv"),
        "--time-column",
        "t_s",
        "--position-column",
        "measured_position_m",
        "--current-column",
        "current_a",
        "--mass",
        "10",
        "--force-constant",
        "10",
    ]
    a, b = _twice(tmp_path, argv)
    assert a == b and "estimate.csv" in a
