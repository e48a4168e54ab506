"""Compiled step of the model-based friction feedforward, optionally with the Kalman
friction observer on the residual.

Each period ``k`` the nominal friction model is advanced over the control period ``T``
at the reference velocity ``v_ref,k`` (the friction kernels' prescribed-velocity mode)
and its force ``F_model,k`` is fed forward with the inertia ``m a_ref,k``:
``i_ff = (F_model,k + F_res,k + m a_ref,k) / k_A``. With the observer, the residual
``F_res`` is the Kalman estimate of ``F - F_model``: the filter sees the applied current
minus the model friction's share of it, ``u_{k-1} - F_model,k-1 / k_A``, and otherwise
runs its own step (:func:`~nanostage.compensators._kernels.kalman.kalman_step`).

Flat parameters (``P_*`` offsets): ``[k_A, m, T, friction code, n_fp, n_fs, observer
flag, inertia flag, friction params (n_fp), Kalman params]``; state ``[F_model,k-1,
friction state (n_fs), Kalman state]``.
"""

from __future__ import annotations

import math

from numba import njit

from ...friction._kernels import step as friction_step
from .kalman import kalman_step

P_KA, P_MASS, P_T, P_FCODE, P_NFP, P_NFS, P_KF, P_INERTIA, P_FP = range(9)
S_FPREV, S_FS = 0, 1


@njit(cache=True, inline="always")
def feedforward_step(p, s, u, y, v_ref, a_ref, out):
    """One period of the feedforward; returns the feedforward current (A)."""
    ka = p[P_KA]
    nfp = int(p[P_NFP])
    nfs = int(p[P_NFS])
    f_res = 0.0
    innov = 0.0
    nis = 0.0
    if p[P_KF] != 0.0:
        kp = P_FP + nfp
        ks = S_FS + nfs
        kalman_step(p[kp:], s[ks:], u - s[S_FPREV] / ka, y, v_ref, out)
        f_res = out[0]
        innov = out[1]
        nis = out[2]
    f_model = friction_step(
        int(p[P_FCODE]), p[P_FP : P_FP + nfp], s[S_FS : S_FS + nfs], v_ref, math.nan, p[P_T]
    )
    s[S_FPREV] = f_model
    out[0] = f_model + f_res
    out[1] = innov
    out[2] = nis
    return (f_model + f_res + p[P_INERTIA] * p[P_MASS] * a_ref) / ka
