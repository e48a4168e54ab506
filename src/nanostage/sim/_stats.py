"""Compiled one-pass statistics of a run, carried across chunks: reversal counting.

A *reversal* of a signal is a turn from rising to falling (or back) by more than ``2 h``:
a peak-to-trough detector with hysteresis ``h`` (Schmitt-trigger style), so noise and
quantisation smaller than ``2 h`` peak to peak never count. A sinusoid of amplitude
above ``h`` reverses twice per period.
"""

from __future__ import annotations

from numba import njit

# state of the reversal counter
R_DIR, R_EXT, R_LO, R_HI, R_COUNT, R_STARTED = range(6)
N_REVERSAL_STATE = 6


@njit(cache=True)
def count_reversals(x, h, state):
    """Advance the reversal counter over ``x`` with hysteresis ``h`` (>= 0).

    ``state`` (length :data:`N_REVERSAL_STATE`, zeros to start) is updated in place:
    the current direction (+1 rising, -1 falling, 0 not yet known), the running extreme,
    the range seen before a direction was known, the count and whether a sample was
    seen. Feeding consecutive slices gives the count of the whole signal.
    """
    direction = state[R_DIR]
    ext = state[R_EXT]
    lo = state[R_LO]
    hi = state[R_HI]
    count = state[R_COUNT]
    started = state[R_STARTED] != 0.0
    span = 2.0 * h
    for i in range(x.size):
        xi = x[i]
        if not started:
            lo = xi
            hi = xi
            started = True
            continue
        if direction == 0.0:
            lo = min(lo, xi)
            hi = max(hi, xi)
            if hi - lo > span:
                # the first move larger than 2 h sets the direction (not a reversal)
                direction = 1.0 if xi == hi else -1.0
                ext = xi
        elif direction > 0.0:
            if xi > ext:
                ext = xi
            elif ext - xi > span:
                count += 1.0
                direction = -1.0
                ext = xi
        else:
            if xi < ext:
                ext = xi
            elif xi - ext > span:
                count += 1.0
                direction = 1.0
                ext = xi
    state[R_DIR] = direction
    state[R_EXT] = ext
    state[R_LO] = lo
    state[R_HI] = hi
    state[R_COUNT] = count
    state[R_STARTED] = 1.0 if started else 0.0
