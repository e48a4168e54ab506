"""The batches of a sweep on disk while it runs, and how a sweep resumes.

A sweep into ``DIR`` works in ``.DIR.sweep-partial/`` beside it: ``sweep.json`` (the
spec's hash and canonical form) and ``batches/batch-NNNNNN.parquet``, each written
atomically (temporary file, then rename) as soon as its task returns. A sweep that is
killed, even by SIGKILL, leaves the finished batches there; running the same spec into the
same ``DIR`` finds them and runs only the others. When every batch is in, ``DIR`` is
published whole by :func:`~nanostage.io.staged_directory` (``runs.parquet``, the summary,
the figures, the report and the batches), and the partial folder is removed. So ``DIR``
appears whole or not at all, and its ``runs.parquet`` is the same whether the sweep ran
in one go or was resumed. Running the same spec into a published ``DIR`` again reuses its
``batches/`` and runs nothing.

A partial folder of another spec (another hash) is refused, never mixed in; a lock
(``flock``) refuses a second sweep into the same ``DIR`` while one runs.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
from pathlib import Path
from typing import Any

from ...io import atomic_write_text
from .runner import BatchResult, columns
from .spec import SweepSpec

SPEC_FILE = "sweep.json"
BATCHES = "batches"
_LOCK = "lock"


def partial_dir(out: Path) -> Path:
    """The folder a sweep into ``out`` works in: ``.NAME.sweep-partial`` beside it.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.

    Returns
    -------
    pathlib.Path
        The partial folder (absolute).
    """
    out = Path(out).absolute()
    return out.parent / f".{out.name}.sweep-partial"


def batch_name(batch: int) -> str:
    """File name of batch ``batch``."""
    return f"batch-{batch:06d}.parquet"


def schema(spec: SweepSpec):
    """The Arrow schema of ``runs.parquet`` (and of every batch file).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.

    Returns
    -------
    pyarrow.Schema
        One field per :func:`~.runner.columns` entry.
    """
    import pyarrow as pa

    types: dict[str, Any] = {
        "run": pa.int64(),
        "plant": pa.int64(),
        "trajectory": pa.string(),
        "compensator": pa.string(),
        "noise_seed": pa.int64(),
        "nrmse_percent": pa.float64(),
        "rms_error_nm": pa.float64(),
        "peak_error_nm": pa.float64(),
        "stable": pa.bool_(),
        "reason": pa.string(),
        "limit_cycle": pa.bool_(),
        "tracking": pa.bool_(),
        "linear_stable": pa.bool_(),
        "disk_margin": pa.float64(),
        "gain_margin_db": pa.float64(),
        "phase_margin_deg": pa.float64(),
        "peak_sensitivity": pa.float64(),
    }
    for name, dist in spec.uncertain:
        types[name] = pa.int64() if dist.integer else pa.float64()
    return pa.schema([(c, types[c]) for c in columns(spec)])


def parquet_bytes(table) -> bytes:
    """``table`` as Parquet bytes (the same table gives the same bytes).

    Parameters
    ----------
    table : pyarrow.Table
        The table.

    Returns
    -------
    bytes
        The file's content.
    """
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


class BatchStore:
    """The partial folder of a sweep into ``out``: finished batches, resume, lock.

    Parameters
    ----------
    out : pathlib.Path
        The output folder.
    spec : SweepSpec
        The sweep.
    """

    def __init__(self, out: Path, spec: SweepSpec) -> None:
        self.out = Path(out).absolute()
        self.spec = spec
        self.root = partial_dir(self.out)
        self.digest = spec.digest()
        self.schema = schema(spec)
        self._lock: Any = None

    # -- opening ---------------------------------------------------------------------------
    def open(self) -> int:
        """Create or reopen the partial folder and take its lock.

        Returns
        -------
        int
            Batches already finished (found here, or reused from a published ``out``).

        Raises
        ------
        ValueError
            The partial folder holds another spec's sweep, or another sweep runs into
            ``out`` now.
        """
        fresh = not self.root.exists()
        if not fresh:
            found = self._read_digest(self.root / SPEC_FILE)
            if found is not None and found != self.digest:
                raise ValueError(
                    f"{self.root} holds an unfinished sweep of another spec (hash {found[:12]}, "
                    f"this spec {self.digest[:12]}): finish it with its own spec, or remove "
                    "that folder to start over"
                )
        (self.root / BATCHES).mkdir(parents=True, exist_ok=True)
        self._take_lock()
        if fresh or not (self.root / SPEC_FILE).is_file():
            text = json.dumps(
                {"digest": self.digest, "spec": self.spec.canonical()}, indent=2, default=str
            )
            atomic_write_text(self.root / SPEC_FILE, text + "\n")
        if fresh:
            self._reuse_published()
        else:
            self._drop_torn()
        return len(self.finished())

    def _read_digest(self, path: Path) -> str | None:
        try:
            return json.loads(path.read_text(encoding="utf-8"))["digest"]
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def _take_lock(self) -> None:
        import fcntl

        fh = open(self.root / _LOCK, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise ValueError(
                f"another sweep is running into {self.out} now ({self.root} is locked)"
            ) from None
        self._lock = fh

    def close(self) -> None:
        """Release the lock (the folder stays)."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def _reuse_published(self) -> None:
        """A published ``out`` of the same spec: its batches count as finished."""
        if self._read_digest(self.out / SPEC_FILE) != self.digest:
            return
        src = self.out / BATCHES
        for b in range(self.spec.batches):
            name = batch_name(b)
            if (src / name).is_file():
                _link_or_copy(src / name, self.root / BATCHES / name)

    # -- batches ---------------------------------------------------------------------------
    def finished(self) -> set[int]:
        """Indices of the batches on disk.

        Returns
        -------
        set of int
            Finished batches.
        """
        done = set()
        for b in range(self.spec.batches):
            if (self.root / BATCHES / batch_name(b)).is_file():
                done.add(b)
        return done

    def table_of(self, result: BatchResult):
        """The rows of a batch as an Arrow table in :func:`schema`.

        Parameters
        ----------
        result : BatchResult
            The batch.

        Returns
        -------
        pyarrow.Table
            Its rows.
        """
        import pyarrow as pa

        return pa.Table.from_pydict(result.rows, schema=self.schema)

    def write(self, result: BatchResult) -> None:
        """Write a batch's rows (atomically: a killed sweep leaves whole files only).

        Temporary file, then rename, without ``fsync``: a killed process leaves the file
        whole or absent (the rename is atomic and the page cache outlives the process);
        after a power loss a file may be torn, which :meth:`open` finds (an unreadable
        Parquet footer) and removes, so that batch runs again. Skipping the ``fsync``
        keeps the client's cost per batch at a write, not a disk flush (a flush took
        10-160 ms on this shared machine).

        Parameters
        ----------
        result : BatchResult
            The batch.
        """
        data = parquet_bytes(self.table_of(result))
        final = self.root / BATCHES / batch_name(result.batch)
        tmp = final.with_name(f".{final.name}.{os.getpid()}.tmp")
        try:
            tmp.write_bytes(data)
            os.replace(tmp, final)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise

    def _drop_torn(self) -> None:
        """Remove batch files that are not whole Parquet files (torn by a power loss) and
        temporary files of killed writers."""
        import pyarrow.parquet as pq

        for path in (self.root / BATCHES).iterdir():
            if path.name.endswith(".tmp"):
                path.unlink(missing_ok=True)
                continue
            try:
                rows = pq.read_metadata(path).num_rows
            except (OSError, ValueError):
                rows = -1
            if rows <= 0:
                path.unlink(missing_ok=True)

    def assemble(self):
        """Every run, in run order, from the batch files.

        Returns
        -------
        pyarrow.Table
            The rows of ``runs.parquet``.

        Raises
        ------
        ValueError
            A batch is missing or does not hold the runs it should.
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        parts = []
        for b in range(self.spec.batches):
            path = self.root / BATCHES / batch_name(b)
            if not path.is_file():
                raise ValueError(f"batch {b} is missing from {self.root}")
            parts.append(pq.read_table(path, schema=self.schema))
        table = pa.concat_tables(parts).combine_chunks()
        runs = table.column("run").to_pylist()
        if runs != list(range(self.spec.total_runs)):
            raise ValueError(
                f"the batches in {self.root} do not hold runs 0 .. {self.spec.total_runs - 1}"
            )
        return table

    def link_batches(self, dest: Path) -> None:
        """Put the batch files into ``dest/batches`` (hard links where possible).

        Parameters
        ----------
        dest : pathlib.Path
            The staged output folder.
        """
        (dest / BATCHES).mkdir()
        for b in range(self.spec.batches):
            name = batch_name(b)
            _link_or_copy(self.root / BATCHES / name, dest / BATCHES / name)
        shutil.copy2(self.root / SPEC_FILE, dest / SPEC_FILE)

    def remove(self) -> None:
        """Remove the partial folder (after publishing)."""
        self.close()
        shutil.rmtree(self.root, ignore_errors=True)


def _link_or_copy(src: Path, dst: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(dst)
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)
