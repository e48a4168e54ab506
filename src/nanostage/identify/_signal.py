"""``scipy.signal`` without ``scipy.stats``: identification's longest import, 40 % shorter.

``scipy.signal`` imports ``scipy.stats`` as it loads, for one function of its peak finder
(``scipy.signal._peak_finding`` takes ``scoreatpercentile``, used by ``find_peaks_cwt``
alone); in SciPy 1.17 that is 0.5 of the 1.1 s of ``import scipy.signal`` (``python -X
importtime -c "import scipy.signal"``). Identification uses the filter design, the
zero-phase filter and Welch's spectrum, never the peak finder. :func:`load` imports
``scipy.signal`` with a stand-in for ``scipy.stats`` that holds only ``scoreatpercentile``
(forwarding to the real one, imported on its first call), and takes the stand-in away as
soon as ``scipy.signal`` is loaded: whatever imports ``scipy.stats`` afterwards gets the
real package, and ``find_peaks_cwt`` still works. Where either package is loaded already,
or a SciPy takes more than that one name from ``scipy.stats``, it is a plain import.
"""

from __future__ import annotations

import importlib
import sys
import types


def _scoreatpercentile(*args, **kwargs):
    from scipy.stats import scoreatpercentile

    return scoreatpercentile(*args, **kwargs)


def load() -> types.ModuleType:
    """Import ``scipy.signal`` (without ``scipy.stats`` where it can) and return it.

    Returns
    -------
    module
        ``scipy.signal``.
    """
    if "scipy.signal" in sys.modules or "scipy.stats" in sys.modules:
        return importlib.import_module("scipy.signal")
    stand_in = types.ModuleType("scipy.stats")
    stand_in.scoreatpercentile = _scoreatpercentile
    sys.modules["scipy.stats"] = stand_in
    try:
        return importlib.import_module("scipy.signal")
    except ImportError:  # this SciPy takes more from scipy.stats: the plain import
        del sys.modules["scipy.stats"]
        return importlib.import_module("scipy.signal")
    finally:
        if sys.modules.get("scipy.stats") is stand_in:
            del sys.modules["scipy.stats"]
