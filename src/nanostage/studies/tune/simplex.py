"""The one search both tunings run: scipy's Nelder-Mead from an axis-aligned simplex."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor

import numpy as np

from ...parallel import process_pool


def nelder_mead(
    objective: Callable[[np.ndarray, Executor], float],
    u0: np.ndarray,
    steps: Sequence[float],
    budget: int,
    executor: Executor | None,
    workers: int,
) -> None:
    """Minimise ``objective(u, pool)`` with scipy's Nelder-Mead from ``u0``.

    The initial simplex is ``u0`` and ``u0 + steps[i] e_i`` for every coordinate ``i``;
    at most ``budget`` evaluations, ``xatol = 1e-3``, ``fatol = 1e-4``. ``objective`` is
    handed ``executor``, or else a process pool of ``workers`` processes (1: this
    process), to run its simulations on; it keeps its own record of what it evaluated.

    Parameters
    ----------
    objective : callable
        ``objective(u, pool) -> float``.
    u0 : numpy.ndarray
        The start (search coordinates).
    steps : sequence of float
        The simplex's edge along each coordinate.
    budget : int
        Most evaluations (scipy's ``maxfev``).
    executor : concurrent.futures.Executor or None
        Where the simulations run (a Dask client's), if not on the local pool.
    workers : int
        Processes of the local pool.
    """
    from scipy.optimize import minimize  # at call time: keeps `import nanostage` light

    with process_pool(workers) as pool:
        simplex = [u0] + [u0 + np.eye(u0.size)[i] * steps[i] for i in range(u0.size)]
        minimize(
            objective,
            u0,
            args=(executor if executor is not None else pool,),
            method="Nelder-Mead",
            options={
                "maxfev": budget,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-3,
                "fatol": 1e-4,
            },
        )
