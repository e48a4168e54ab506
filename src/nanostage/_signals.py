"""SIGINT and SIGTERM as exceptions in the main thread, held back where they must not land.

The command line installs :func:`handle` for both signals: SIGINT raises
``KeyboardInterrupt`` and SIGTERM :class:`Terminated`, so every ``finally`` (staging
folders, worker pools) runs and the command ends in one line. A few steps must not be
cut in two: forking a worker (an exception raised inside Python's at-fork hooks is
printed and ignored) and publishing an output folder. Inside :func:`deferred` a signal is
remembered and raised when the block ends. Elsewhere a signal can still land where Python
cannot raise (a ctypes callback of numba's code cache, a destructor): the interpreter would
print "Exception ignored" and go on. :func:`unraisable_hook` catches exactly those and
delivers the signal again a moment later, when the main thread is back in ordinary code.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

_pending: list[int] = []
_depth = 0
# a signal is being raised: repeats are ignored while the first one unwinds the run
_fired = False
_last: int | None = None
# the command has reported the signal: nothing is to be sent again
_reported = False


class Terminated(BaseException):
    """SIGTERM, raised in the main thread; a ``BaseException`` so that no
    ``except Exception`` swallows it."""


def reset() -> None:
    """Forget earlier signals (at the start of a command run in this process)."""
    global _fired, _last, _reported
    _fired = False
    _last = None
    _reported = False
    _pending.clear()


def reported() -> None:
    """The command has reported the signal and is ending: a pending re-send is dropped."""
    global _reported
    _reported = True


def raised() -> int | None:
    """The signal raised since :func:`reset`, if any: a C extension can turn the exception
    into another one (an import that fails with ``ImportError``), and the command line
    then still reports the signal.

    Returns
    -------
    int or None
        The signal number.
    """
    return _last


def _raise_for(signum: int) -> None:
    global _fired, _last
    _fired = True
    _last = signum
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def handle(signum: int, frame: object) -> None:
    """Signal handler: raise for ``signum`` now, or at the end of a :func:`deferred` block.

    Parameters
    ----------
    signum : int
        The signal.
    frame : frame
        Unused (the interpreter's frame).
    """
    if _fired:
        return
    if _depth:
        _pending.append(signum)
        return
    _raise_for(signum)


@contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back until the block ends, then raise the first one.

    Yields
    ------
    None
    """
    global _depth
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0 and _pending:
            signum = _pending[0]
            _pending.clear()
            _raise_for(signum)


#: a signal that landed where it could not be raised is sent again after this (s)
RESEND_DELAY_S = 0.02


def _resend(signum: int) -> None:
    time.sleep(RESEND_DELAY_S)
    if not _reported:  # the signal surfaced meanwhile and was reported: done
        os.kill(os.getpid(), signum)


def unraisable_hook(unraisable) -> None:
    """``sys.unraisablehook``: a signal's exception swallowed in a callback is sent again;
    once a signal is ending the run, other unraisable errors are not printed.

    Parameters
    ----------
    unraisable : object
        What the interpreter passes (``exc_type``, ``exc_value``, ...); any other
        exception goes to the interpreter's own hook.
    """
    global _fired
    exc = unraisable.exc_value
    if isinstance(exc, KeyboardInterrupt | Terminated):
        _fired = False
        signum = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM
        threading.Thread(target=_resend, args=(signum,), daemon=True).start()
        return
    if _last is not None:
        # a signal is ending the run: what a library it interrupted half-way reports from
        # its destructors (llvmlite's, for one) is the interruption's noise, not news
        return
    sys.__unraisablehook__(unraisable)
