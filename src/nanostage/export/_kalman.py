"""C emitter of the Kalman friction observer (compensator kind ``"kalman"``).

The C mirrors :func:`nanostage.compensators._kernels.kalman.kalman_step` operation for
operation, in the same order (C99 without ``-ffast-math`` neither reassociates nor
contracts ``a * b + c`` into a fused multiply-add unless told to), on the parameters the
loop packs (:meth:`KalmanFrictionObserver.pack`): in float64 the export computes the
same numbers as the compiled loop, to the bit. The filter runs in the scaled coordinates
``x_s = x / d``, ``d = sqrt(diag(Q))``, which keep the paper's tuning (up to 1e35 in nm
units, 1e17 N^2 in SI) within float32's range too.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..compensators._kernels import kalman as kk
from ._base import CompensatorC
from ._precision import Precision

# R laws: (title, members of the parameter struct, their values from the packed law,
# C expression of R_k from ``v_pred`` and ``p``); one entry per packed law kind
RLaw = tuple[str, str, Callable[[np.ndarray], list[float]], str]
R_LAWS: dict[int, RLaw] = {
    kk.CONSTANT: (
        "constant R",
        "    ns_real R;          /* measurement variance R (scaled: m^2 / d[0]^2) */\n",
        lambda r: [r[kk.R_BASE]],
        "p->R",
    ),
    kk.VELOCITY_SCALED: (
        "velocity-scaled R, R_k = R min(1 + (|v_pred| / v_ref)^exponent, max_factor)",
        "    ns_real R;          /* base measurement variance R (scaled: m^2 / d[0]^2) */\n"
        "    ns_real v_ref;      /* speed at which R has doubled (m/s) */\n"
        "    ns_real exponent;\n"
        "    ns_real max_factor;\n",
        lambda r: [r[kk.R_BASE], r[kk.R_VREF], r[kk.R_EXP], r[kk.R_MAX]],
        "p->R * ns_min(NS_R(1.0) + NS_POW(NS_FABS(v_pred) / p->v_ref, p->exponent), p->max_factor)",
    ),
}
R_LAW_NAMES = {kk.CONSTANT: "constant", kk.VELOCITY_SCALED: "velocity-scaled"}

_TYPES = """\
/* Kalman friction observer on [x, v, F, dF/dt], scaled: x_s = x / d, d = sqrt(diag(Q)) */
typedef struct ns_kalman_params {{
    ns_real F[16];      /* scaled transition D^-1 F D, row-major, upper triangular */
    ns_real B[4];       /* scaled input D^-1 B (per A) */
    ns_real Q[16];      /* scaled process noise D^-1 Q D^-1 */
    ns_real d[4];       /* scaling d (m, m/s, N, N/s per scaled unit) */
    ns_real k_a;        /* the observer's nominal force constant k_A (N/A) */
{law}}} ns_kalman_params;

typedef struct ns_kalman_state {{
    ns_real x[4];       /* scaled estimate */
    ns_real P[16];      /* scaled covariance, row-major, kept exactly symmetric */
}} ns_kalman_state;
"""

_FUNCTIONS = """\
/* One predict(u) + update(y) of the scaled filter (the compiled loop's kalman_step),
   unrolled: each sum is the kernel's loop written out, term by term in its order (C
   adds left to right), so the numbers are the kernel's. Writes F_hat (N) and the
   innovation (m), returns the feedforward F_hat / k_A (A). */
static ns_real ns_kalman_step(const ns_kalman_params *restrict p, ns_kalman_state *restrict s,
                              ns_real u, ns_real y, ns_real *restrict f_hat,
                              ns_real *restrict innovation)
{{
    ns_real tmp[16];
    ns_real k[4];
    ns_real Rk, innov, S, v_pred;
    const ns_real z = y / p->d[0];
{body}    *f_hat = s->x[2] * p->d[2];
    *innovation = innov * p->d[0];
    return *f_hat / p->k_a;
}}
"""


def _sum(first: str, terms: list[str]) -> str:
    """``first + t0 + t1 + ...``: C adds left to right, as the kernel's ``acc +=``."""
    return " + ".join([first, *terms])


def _step_body(law_title: str, law_expr: str) -> str:
    """The statements of :func:`kalman_step`, its loops unrolled in their order."""
    n = kk.NX
    out = ["    /* predict: x = F x + B u (F upper triangular: row i reads x[j >= i] only) */"]
    for i in range(n):
        terms = [f"p->F[{n * i + j}] * s->x[{j}]" for j in range(i, n)]
        out.append(f"    s->x[{i}] = {_sum(f'p->B[{i}] * u', terms)};")
    out.append("    /* P = F P F' + Q: tmp = F P, then the upper triangle of tmp F', mirrored */")
    for i in range(n):
        for j in range(n):
            terms = [f"p->F[{n * i + m}] * s->P[{n * m + j}]" for m in range(i, n)]
            out.append(f"    tmp[{n * i + j}] = {_sum('NS_R(0.0)', terms)};")
    for i in range(n):
        for j in range(i, n):
            terms = [f"tmp[{n * i + m}] * p->F[{n * j + m}]" for m in range(j, n)]
            out.append(f"    s->P[{n * i + j}] = {_sum(f'p->Q[{n * i + j}]', terms)};")
            if i != j:
                out.append(f"    s->P[{n * j + i}] = s->P[{n * i + j}];")
    out += [
        f"    /* R_k: {law_title} */",
        "    v_pred = s->x[1] * p->d[1];",
        "    (void)v_pred;",
        f"    Rk = {law_expr};",
        "    /* innovation z - H x, S = H P H' + R_k, K = P H' / S (H = e0) */",
        "    innov = z - s->x[0];",
        "    S = s->P[0] + Rk;",
    ]
    out += [f"    k[{i}] = s->P[{n * i}] / S;" for i in range(n)]
    out += [f"    s->x[{i}] += k[{i}] * innov;" for i in range(n)]
    out += [
        "    /* Joseph form P = (I - K H) P (I - K H)' + K R_k K': A = (I - K H) P has rows",
        "       P[i, :] - k_i P[0, :], and (A (I - K H)')[i, j] = A[i, j] - A[i, 0] k_j */",
    ]
    for i in range(n):
        for j in range(n):
            out.append(f"    tmp[{n * i + j}] = s->P[{n * i + j}] - k[{i}] * s->P[{j}];")
    for i in range(n):
        for j in range(i, n):
            expr = f"tmp[{n * i + j}] - tmp[{n * i}] * k[{j}] + k[{i}] * Rk * k[{j}]"
            out.append(f"    s->P[{n * i + j}] = {expr};")
            if i != j:
                out.append(f"    s->P[{n * j + i}] = s->P[{n * i + j}];")
    return "\n".join(out) + "\n"


def emit_kalman(compensator, precision: Precision) -> CompensatorC:
    """The observer's parameters and step as C, from its packed arrays.

    Parameters
    ----------
    compensator : KalmanFrictionObserver
        The observer (built on the nominal stage).
    precision : Precision
        The arithmetic type.

    Returns
    -------
    CompensatorC
        The pieces.

    Raises
    ------
    ValueError
        If its R law has no C form here (the message names the supported ones).
    """
    _, p, s0 = compensator.pack(0.0)
    law_kind = int(p[kk.P_R + kk.R_KIND])
    if law_kind not in R_LAWS:
        raise ValueError(
            f"the C export has no form of the observer's R schedule "
            f"{type(compensator.r_schedule).__name__} (packed kind {law_kind}); supported: "
            + ", ".join(R_LAW_NAMES.values())
        )
    if s0.size != kk.S_R:
        raise ValueError(
            f"the C export supports R laws without state; "
            f"{type(compensator.r_schedule).__name__} keeps {s0.size - kk.S_R} values"
        )
    title, members, values, expr = R_LAWS[law_kind]
    lit = precision.literal
    d = p[kk.P_D : kk.P_D + 4]
    x0_si = float(compensator.x0[0])
    # the packed start at 0 is the scaled SI start: x0 / d (pack adds the position to
    # x0[0] before scaling, which init_at repeats in C)
    if s0[kk.S_X] != (x0_si + 0.0) / d[0]:
        raise ValueError("KalmanFrictionObserver.pack changed its layout: update the C export")
    params = ",\n        ".join(
        [
            precision.array(p[kk.P_F : kk.P_F + 16]),
            precision.array(p[kk.P_B : kk.P_B + 4]),
            precision.array(p[kk.P_Q : kk.P_Q + 16]),
            precision.array(d),
            lit(p[kk.P_KA]),
            *[lit(v) for v in values(p[kk.P_R : kk.P_R + kk.N_SCHEDULE])],
        ]
    )
    lines = [
        "    {",
        f"        const ns_kalman_params kalman = {{\n        {params}}};",
        f"        const ns_real x_start[4] = {precision.array(s0[kk.S_X : kk.S_X + 4])};",
        f"        const ns_real P_start[16] = {precision.array(s0[kk.S_P : kk.S_P + 16])};",
        "        int i;",
        "        c->p.kalman = kalman;",
        "        for (i = 0; i < 4; ++i) {",
        "            c->kalman.x[i] = x_start[i];",
        "        }",
        "        /* pack(x0): the estimate's position x0[0] + x0, scaled */",
        f"        c->kalman.x[0] = ({lit(x0_si)} + (ns_real)x0) / kalman.d[0];",
        "        for (i = 0; i < 16; ++i) {",
        "            c->kalman.P[i] = P_start[i];",
        "        }",
        "    }",
    ]
    law_name = R_LAW_NAMES[law_kind]
    return CompensatorC(
        title=f"Kalman friction observer, {law_name} R",
        types=_TYPES.format(law=members),
        param_member="ns_kalman_params kalman;",
        state_member="ns_kalman_state kalman;",
        functions=_FUNCTIONS.format(body=_step_body(title, expr)),
        init="\n".join(lines) + "\n",
        step=(
            "    u_ff = ns_kalman_step(&c->p.kalman, &c->kalman, c->u_prev, y, &c->f_hat,\n"
            "                          &c->innovation);\n"
        ),
    )
