"""An output folder appears whole or not at all; stale staging of dead runs is removed;
Ctrl-C and SIGTERM end a run in one line with exit 130 / 143 and no staging left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nanostage.io import RUN_FILE, check_output_folder, staged_directory
from nanostage.io.atomic import remove_stale


def _publish(out: Path, files: dict[str, str], meta=None) -> None:
    with staged_directory(out, meta=meta) as stage:
        for name, text in files.items():
            (stage / name).write_text(text)
        # nothing reaches the final folder while the run is still writing
        assert not out.exists() or (out / "a.txt").read_text() != files.get("a.txt")


def test_new_folder_appears_whole_with_its_run_file(tmp_path):
    out = tmp_path / "run"
    _publish(out, {"a.txt": "1", "b.txt": "2"}, meta={"wall_time_s": 1.5})
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt", RUN_FILE]
    run = json.loads((out / RUN_FILE).read_text())
    assert run["wall_time_s"] == 1.5 and "nanostage_version" in run
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no staging left


def test_existing_output_folder_is_replaced_whole(tmp_path):
    out = tmp_path / "run"
    _publish(out, {"a.txt": "old", "stale.txt": "x"})
    _publish(out, {"a.txt": "new"})
    # the old folder's files are gone with it: no mix of two runs
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", RUN_FILE]
    assert (out / "a.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_failure_leaves_the_old_folder_and_no_staging(tmp_path):
    out = tmp_path / "run"
    _publish(out, {"a.txt": "old"})
    with pytest.raises(RuntimeError), staged_directory(out) as stage:
        (stage / "a.txt").write_text("half")
        raise RuntimeError("boom")
    assert (out / "a.txt").read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_a_folder_no_run_wrote_is_never_replaced(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match="no nanostage run wrote"):
        check_output_folder(mine)
    with pytest.raises(ValueError, match="no nanostage run wrote"), staged_directory(mine):
        pass
    assert (mine / "thesis.tex").read_text() == "precious"
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        check_output_folder(tmp_path / "file")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert check_output_folder(empty) == empty


def test_staging_of_dead_processes_is_removed_live_ones_kept(tmp_path):
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        capture_output=True,
        text=True,
        check=True,
    )
    dead_pid = int(dead.stdout)
    stale = tmp_path / f".run.staging.{dead_pid}.abc"
    stale.mkdir()
    (stale / "half.csv").write_text("1,2")
    live = tmp_path / f".run.staging.{os.getpid()}.def"
    live.mkdir()
    assert remove_stale(tmp_path, "run") == [stale]
    assert not stale.exists() and live.exists()


def test_cli_refuses_a_user_folder_in_one_line(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    proc = subprocess.run(
        [sys.executable, "-m", "nanostage.cli", "friction-tour", "--out", str(mine)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--out" in proc.stderr
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_negative_numbers_are_values_not_options(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "nanostage.cli",
            "simulate",
            "--amplitude-nm",
            "-inf",
            "--out",
            str(tmp_path / "x"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "--amplitude-nm" in proc.stderr and "'-inf'" in proc.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.serial
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_ends_reproduce_cleanly_with_its_workers(tmp_path, sig, status):
    out = tmp_path / "rep"
    proc = subprocess.Popen(
        [sys.executable, "-m", "nanostage.cli", "reproduce", "--workers", "2", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(4.0)  # in the middle of the simulations, the workers busy
    children = _children(proc.pid)
    sent = time.perf_counter()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    elapsed = time.perf_counter() - sent
    assert proc.returncode == status, err
    # the program's messages, without reproduce's progress lines ("reproduce 5/56: ...")
    err = "".join(x for x in err.splitlines(keepends=True) if not x.startswith("reproduce "))
    assert "Traceback" not in err and err.strip().count("\n") == 0, err
    assert elapsed < 2.0, elapsed
    assert not out.exists() and list(tmp_path.iterdir()) == []
    time.sleep(0.2)
    assert all(not Path(f"/proc/{c}").exists() or _zombie(c) for c in children), children


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] == "Z"
    except OSError:
        return True
