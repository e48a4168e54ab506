"""Atomic file output: write to a temporary sibling, then rename over the final name."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .._signals import deferred


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically.

    The bytes go to a temporary file in the same directory, are flushed to disk, and the
    file is renamed over ``path``: a reader sees the old file or the whole new one.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file; its directory must exist.
    data : bytes
        Content to write.

    Returns
    -------
    pathlib.Path
        The destination path.
    """
    dest = Path(path)
    fd, tmp = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp creates 0600; give the file the mode an ordinary open() would
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return dest


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file; its directory must exist.
    text : str
        Content to write.

    Returns
    -------
    pathlib.Path
        The destination path.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


#: the file every output folder holds: the run's metadata (version, time, command), kept
#: apart so that the rest of the folder is the same for the same inputs and seed; it also
#: marks a folder as one that a later run may replace
RUN_FILE = "run.json"
_STAGING, _OLD = "staging", "old"
# renameat2(2) flag: swap two paths atomically (Linux >= 3.15, glibc >= 2.28)
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def check_output_folder(out: str | os.PathLike) -> Path:
    """Refuse an output folder that a run must not replace.

    A run may publish into a path that does not exist, an empty folder, or a folder a
    previous run published (it holds :data:`RUN_FILE`). Anything else (a file, a folder
    of the user's own) is refused, so that ``--out ~`` can never replace a home folder.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.

    Returns
    -------
    pathlib.Path
        ``out`` as a path.

    Raises
    ------
    ValueError
        Naming the folder and why it is refused.
    """
    final = Path(out)
    try:
        if not final.exists() and not final.is_symlink():
            return final
        if final.is_symlink() or not final.is_dir():
            raise ValueError(f"{str(final)!r} exists and is not a folder")
        if next(final.iterdir(), None) is None or (final / RUN_FILE).is_file():
            return final
    except OSError as exc:
        raise ValueError(f"{str(final)!r} is not usable: {exc.strerror or exc}") from None
    raise ValueError(
        f"{str(final)!r} is a folder that no nanostage run wrote (it has no {RUN_FILE}); "
        "give a new or empty folder"
    )


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_stale(parent: Path, name: str) -> list[Path]:
    """Remove the staging folders of ``name`` that processes no longer alive left behind.

    A run stages into ``.NAME.staging.PID.*`` beside its output folder; a run killed
    (SIGKILL, power loss) before it could clean up leaves that folder. Every later run
    removes those whose process is gone.

    Parameters
    ----------
    parent : pathlib.Path
        The folder holding the output folder.
    name : str
        The output folder's name.

    Returns
    -------
    list of pathlib.Path
        The folders removed.
    """
    removed = []
    prefix = f".{name}.{_STAGING}."
    try:
        entries = list(parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(prefix):
            continue
        pid_text = entry.name[len(prefix) :].split(".", 1)[0]
        if pid_text.isdigit() and not _alive(int(pid_text)) and entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders ``a`` and ``b`` in one atomic step; False where the system can't."""
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    renameat2.argtypes += [ctypes.c_uint]
    rc = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    return rc == 0


def _publish(stage: Path, final: Path) -> None:
    """Put the folder ``stage`` at ``final`` with one rename (one atomic swap if it exists)."""
    if not final.exists():
        os.rename(stage, final)
        return
    if not _exchange(stage, final):
        # no atomic swap: move the old folder aside, then the new one in
        aside = Path(tempfile.mkdtemp(dir=final.parent, prefix=stage.name + ".old."))
        os.rename(final, aside / final.name)
        os.rename(stage, final)
        os.rename(aside / final.name, stage)
        aside.rmdir()
    # ``stage`` now holds the old folder
    shutil.rmtree(stage, ignore_errors=True)


@contextlib.contextmanager
def staged_directory(out: str | os.PathLike, meta: dict | None = None) -> Iterator[Path]:
    """Stage a run's output folder beside ``out`` and publish it whole, or not at all.

    The files are written into ``.NAME.staging.PID.*`` beside ``out``; when the block
    succeeds, :data:`RUN_FILE` is added (``meta``, JSON) and the folder is published with
    one rename, or, when ``out`` is a folder an earlier run published, one atomic swap
    (Linux ``renameat2``; elsewhere two renames): a reader sees the old folder or the whole
    new one. On any exception, a signal turned into one included, the staging folder is
    removed and ``out`` is left as it was. Staging folders of dead processes are removed
    first (:func:`remove_stale`); ``out`` must pass :func:`check_output_folder`.

    Parameters
    ----------
    out : str or os.PathLike
        Final output folder.
    meta : dict, optional
        The run's metadata for :data:`RUN_FILE` (what differs between two identical runs:
        wall time); the nanostage version and the time of publishing are added.

    Yields
    ------
    pathlib.Path
        The staging folder to write into.
    """
    import datetime
    import json

    from .._version import __version__

    final = Path(out)
    check_output_folder(final)
    parent = final.absolute().parent
    parent.mkdir(parents=True, exist_ok=True)
    final = parent / final.name
    remove_stale(parent, final.name)
    stage = Path(tempfile.mkdtemp(dir=parent, prefix=f".{final.name}.{_STAGING}.{os.getpid()}."))
    try:
        yield stage
        created = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
        run = {"nanostage_version": __version__, "created_utc": created, **(meta or {})}
        atomic_write_text(stage / RUN_FILE, json.dumps(run, indent=2, default=str) + "\n")
        os.chmod(stage, 0o777 & ~_umask())
        check_output_folder(final)
        with deferred():  # a signal now would leave the old folder in the staging one
            _publish(stage, final)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
