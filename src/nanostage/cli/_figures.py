"""A figure process: forked by a command, it imports matplotlib while the command
computes, then renders the figures it is handed.

``nanostage simulate`` spends its start-up on independent work: numba's first
cached-kernel load, SciPy, the loop, the trace, and matplotlib's figure machinery (its
artists' docstring set-up alone is a third of that import) with the figure's rendering.
A process forked before the compute imports matplotlib meanwhile; it then gets the
figure's data (pickled: the run's min/max envelope, a few thousand points) and sends back
the PNG's bytes, which the command writes into its staging folder. The worker never
writes into the output folder itself, so an error or a signal that discards the staging
folder cannot race with it. The pool is :func:`nanostage.parallel.forked_pool` (the
process pools of the studies and of ``nanostage identify`` are the same): SIGINT belongs
to the command, the worker ends with SIGTERM and with the command's death, and it is
joined on the way out (no zombie).
"""

from __future__ import annotations

import errno
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..report.plotting import png_bytes


def load_matplotlib() -> None:
    """Import what a pyplot-free figure needs: :class:`matplotlib.figure.Figure` and the
    Agg canvas (the figure process's first job)."""
    import matplotlib.backends.backend_agg
    import matplotlib.figure  # noqa: F401


def render_png(job: tuple[Callable[..., Any], tuple, dict]) -> bytes:
    """The PNG of ``func(*args, **kwargs)``'s figure, the figure released.

    Parameters
    ----------
    job : tuple
        ``(func, args, kwargs)``: a module-level function returning a
        :class:`matplotlib.figure.Figure`, and its arguments (all picklable).

    Returns
    -------
    bytes
        The PNG file's content (what ``fig.savefig(path, dpi=DPI)`` writes, DPI the
        resolution of :func:`nanostage.report.plotting.save_png`).
    """
    func, args, kwargs = job
    return png_bytes(func(*args, **kwargs))


class FigureProcess:
    """Renders figures in the forked process (or here, where ``fork`` is missing).

    Parameters
    ----------
    pool : concurrent.futures.Executor or None
        The one-worker pool of :func:`figure_process`; None renders in this process.
    """

    def __init__(self, pool) -> None:
        self._pool = pool

    def render(self, func: Callable[..., Any], *args: Any, **kwargs: Any) -> Future:
        """Start rendering ``func(*args, **kwargs)``'s figure.

        Parameters
        ----------
        func : callable
            A module-level function returning a :class:`matplotlib.figure.Figure`
            (pickled by name for the figure process).
        *args, **kwargs
            Its arguments, picklable.

        Returns
        -------
        concurrent.futures.Future
            The PNG's bytes, for :meth:`write`.
        """
        job = (func, args, kwargs)
        if self._pool is not None:
            return self._pool.submit(render_png, job)
        done: Future = Future()
        done.set_result(render_png(job))
        return done

    @staticmethod
    def write(pending: Future, path: Path, shown: str | Path) -> Path:
        """Wait for ``pending`` and write its PNG to ``path`` atomically.

        Parameters
        ----------
        pending : concurrent.futures.Future
            From :meth:`render`.
        path : pathlib.Path
            The file (in the staging folder).
        shown : str or pathlib.Path
            The file as the user knows it, for the error message.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        OSError
            The figure process ended before it sent the figure (killed, out of memory):
            the command line reports it in one line, exit status 2.
        """
        from concurrent.futures.process import BrokenProcessPool

        from ..io import atomic_write_bytes

        try:
            png = pending.result()
        except BrokenProcessPool:
            why = f"the figure process ended before it drew {Path(shown).name}"
            raise OSError(errno.EIO, why, str(shown)) from None
        return atomic_write_bytes(path, png)


@contextmanager
def figure_process() -> Iterator[FigureProcess]:
    """Fork the figure process now and have it import matplotlib (:func:`load_matplotlib`).

    The fork copies what is imported so far: the modules the figures are drawn by should
    be (a job's function is unpickled by importing its module), matplotlib need not be.
    On leaving, the worker is joined; on an exception (a usage error, Ctrl-C, SIGTERM) it
    is ended at once. Without ``fork`` (Windows) figures render in this process.

    Yields
    ------
    FigureProcess
        Where to render.
    """
    from .. import parallel
    from .._signals import deferred

    if not parallel.can_fork():
        yield FigureProcess(None)
        return
    with parallel.forked_pool(1) as pool:
        with deferred():  # the worker forks in submit: no signal may land in the fork
            pool.submit(load_matplotlib)
        yield FigureProcess(pool)
