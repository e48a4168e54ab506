"""Compiled statistics of a run, carried across chunks: reversal counting, and the
moments of one chunk (:func:`chunk_moments`) that :class:`~.verdicts.RunStats` merges.

A *reversal* of a signal is a turn from rising to falling (or back) by more than ``2 h``:
a peak-to-trough detector with hysteresis ``h`` (Schmitt-trigger style), so noise and
quantisation smaller than ``2 h`` peak to peak never count. A sinusoid of amplitude
above ``h`` reverses twice per period.
"""

from __future__ import annotations

from numba import njit

# the moments of a chunk (chunk_moments' output)
M_MEAN_R, M_MEAN_Y, M_M2_R, M_M2_Y, M_C_RY, M_SUM_E2, M_PEAK = range(7)
M_R_LO, M_R_HI, M_Y_LO, M_Y_HI = 7, 8, 9, 10
N_MOMENTS = 11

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


@njit(cache=True)
def chunk_moments(r, y, out):
    """Moments of one chunk of reference ``r`` and measured ``y`` (same length, >= 1).

    Two passes in sample order: the means, then the centred sums
    ``sum (r - mean_r)^2``, ``sum (y - mean_y)^2``, ``sum (r - mean_r)(y - mean_y)``, the
    squared error ``sum (r - y)^2``, the peak ``max |r - y|`` and the ranges, written to
    ``out`` (``M_*`` offsets). One compiled pass over the chunk where NumPy made a dozen
    (and its dot products went to a BLAS that may spin threads).
    """
    n = r.size
    sr = 0.0
    sy = 0.0
    for i in range(n):
        sr += r[i]
        sy += y[i]
    mr = sr / n
    my = sy / n
    m2r = 0.0
    m2y = 0.0
    cry = 0.0
    se = 0.0
    peak = 0.0
    r_lo = r[0]
    r_hi = r[0]
    y_lo = y[0]
    y_hi = y[0]
    for i in range(n):
        ri = r[i]
        yi = y[i]
        dr = ri - mr
        dy = yi - my
        e = ri - yi
        m2r += dr * dr
        m2y += dy * dy
        cry += dr * dy
        se += e * e
        peak = max(peak, abs(e))
        r_lo = min(r_lo, ri)
        r_hi = max(r_hi, ri)
        y_lo = min(y_lo, yi)
        y_hi = max(y_hi, yi)
    out[M_MEAN_R] = mr
    out[M_MEAN_Y] = my
    out[M_M2_R] = m2r
    out[M_M2_Y] = m2y
    out[M_C_RY] = cry
    out[M_SUM_E2] = se
    out[M_PEAK] = peak
    out[M_R_LO] = r_lo
    out[M_R_HI] = r_hi
    out[M_Y_LO] = y_lo
    out[M_Y_HI] = y_hi
