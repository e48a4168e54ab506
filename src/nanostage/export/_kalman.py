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
from dataclasses import dataclass

import numpy as np

from ..compensators._kernels import kalman as kk
from ._base import CompensatorC
from ._precision import Precision

_VELOCITY_MEMBERS = (
    "    ns_real R;          /* base measurement variance R (scaled: m^2 / d[0]^2) */\n"
    "    ns_real v_ref;      /* speed at which R has doubled (m/s) */\n"
    "    ns_real exponent;\n"
    "    ns_real max_factor;\n"
)
_ADAPTIVE_MEMBERS = (
    "    ns_real R;          /* prior measurement variance R (scaled: m^2 / d[0]^2) */\n"
    "    ns_real max_factor; /* R_k <= max_factor R */\n"
    "    ns_real floor;      /* R_k >= floor (scaled) */\n"
)
_MEHRA_STEP = """\
    /* R_k = clip(mean over the last N of (nu_j^2 - H P-_j H'), floor, max_factor R), the
       prior R until the window is full (Mehra 1972), in a ring buffer */
    val = innov * innov - s->P[0];
    if (s->count < {n}) {{
        s->buf[s->count] = val;
        s->sum += val;
        s->count += 1;
    }} else {{
        s->sum += val - s->buf[s->head];
        s->buf[s->head] = val;
        s->head = s->head + 1 < {n} ? s->head + 1 : 0;
        if (s->head == 0) {{
            /* once per window the running sum is recomputed: its rounding never drifts */
            int j;
            ns_real acc = NS_R(0.0);
            for (j = 0; j < {n}; ++j) {{
                acc += s->buf[j];
            }}
            s->sum = acc;
        }}
    }}
    if (s->count < {n}) {{
        Rk = p->R;
    }} else {{
        s->r = ns_min(ns_max(s->sum / NS_R({n}.0), p->floor), p->R * p->max_factor);
        Rk = s->r;
    }}
"""
_SAGE_HUSA_STEP = """\
    /* Sage-Husa: R_k = clip((1 - d_k) R_k-1 + d_k (nu_k^2 - H P-_k H'), floor,
       max_factor R), d_k = (1 - b) / (1 - b^(k+1)), R_0 = R */
    s->k += 1.0;
    dk = (NS_R(1.0) - p->forgetting) / (NS_R(1.0) - NS_POW(p->forgetting, (ns_real)(s->k + 1.0)));
    prev = s->k > 1.0 ? s->r : p->R;
    val = (NS_R(1.0) - dk) * prev + dk * (innov * innov - s->P[0]);
    s->r = ns_min(ns_max(val, p->floor), p->R * p->max_factor);
    Rk = s->r;
"""


@dataclass(frozen=True)
class RLaw:
    """The C form of one packed R law (``kalman.R_KIND``).

    Parameters
    ----------
    name : str
        Its name in the title and the refusals.
    members : str
        Members of the parameter struct.
    values : callable
        Their values from the packed law ``r`` (scaled).
    step : callable
        The statements computing ``Rk`` from ``v_pred``, ``v_r``, ``innov`` and
        ``s->P[0]`` (``H P- H'``), given the packed law.
    state : callable
        Members of the state struct for the packed law ("" for none), all zero at rest.
    """

    name: str
    members: str
    values: Callable[[np.ndarray], list[float]]
    step: Callable[[np.ndarray], str]
    state: Callable[[np.ndarray], str] = lambda r: ""


def _window(r: np.ndarray) -> int:
    return int(r[kk.R_WINDOW])


R_LAWS: dict[int, RLaw] = {
    kk.CONSTANT: RLaw(
        "constant",
        "    ns_real R;          /* measurement variance R (scaled: m^2 / d[0]^2) */\n",
        lambda r: [r[kk.R_BASE]],
        lambda r: "    /* R_k = R */\n    Rk = p->R;\n",
    ),
    kk.VELOCITY_SCALED: RLaw(
        "velocity-scaled",
        _VELOCITY_MEMBERS,
        lambda r: [r[kk.R_BASE], r[kk.R_VREF], r[kk.R_EXP], r[kk.R_MAX]],
        lambda r: (
            "    /* R_k = R min(1 + (|v_pred| / v_ref)^exponent, max_factor) */\n"
            "    Rk = p->R * ns_min(NS_R(1.0) + NS_POW(NS_FABS(v_pred) / p->v_ref, p->exponent),\n"
            "                       p->max_factor);\n"
        ),
    ),
    kk.REFERENCE_SCALED: RLaw(
        "reference-scaled",
        _VELOCITY_MEMBERS,
        lambda r: [r[kk.R_BASE], r[kk.R_VREF], r[kk.R_EXP], r[kk.R_MAX]],
        lambda r: (
            "    /* R_k = R min(1 + (|v_r| / v_ref)^exponent, max_factor), v_r the reference's */\n"
            "    Rk = p->R * ns_min(NS_R(1.0) + NS_POW(NS_FABS(v_r) / p->v_ref, p->exponent),\n"
            "                       p->max_factor);\n"
        ),
    ),
    kk.COVARIANCE_MATCHING: RLaw(
        "covariance-matching (Mehra)",
        _ADAPTIVE_MEMBERS,
        lambda r: [r[kk.R_BASE], r[kk.R_MAX], r[kk.R_FLOOR]],
        lambda r: _MEHRA_STEP.format(n=_window(r)),
        lambda r: (
            "    int count;          /* innovations seen, up to the window N */\n"
            "    int head;           /* oldest entry of the full ring */\n"
            "    ns_real sum;        /* running sum of the window */\n"
            "    ns_real r;          /* last R_k once the window is full (scaled) */\n"
            f"    ns_real buf[{_window(r)}];   /* the window of nu^2 - H P- H' (scaled) */\n"
        ),
    ),
    kk.SAGE_HUSA: RLaw(
        "Sage-Husa",
        _ADAPTIVE_MEMBERS + "    ns_real forgetting; /* forgetting factor b */\n",
        lambda r: [r[kk.R_BASE], r[kk.R_MAX], r[kk.R_FLOOR], r[kk.R_FORGET]],
        lambda r: _SAGE_HUSA_STEP,
        lambda r: (
            "    double k;           /* steps taken (exact integer in double) */\n"
            "    ns_real r;          /* R_k of the last step (scaled) */\n"
        ),
    ),
}
#: the state each law keeps after the filter's (kalman.S_R onwards), from the packed law
STATE_SIZE: dict[int, Callable[[np.ndarray], int]] = {
    kk.CONSTANT: lambda r: 0,
    kk.VELOCITY_SCALED: lambda r: 0,
    kk.REFERENCE_SCALED: lambda r: 0,
    kk.COVARIANCE_MATCHING: lambda r: kk.RS_BUF + _window(r),
    kk.SAGE_HUSA: lambda r: kk.RS_COUNT + 1,
}
R_LAW_NAMES = {kind: law.name for kind, law in R_LAWS.items()}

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
{state}}} ns_kalman_state;
"""

_FUNCTIONS = """\
/* One predict(u) + update(y) of the scaled filter (the compiled loop's kalman_step),
   unrolled: each sum is the kernel's loop written out, term by term in its order (C
   adds left to right), so the numbers are the kernel's. v_r: the reference velocity
   (m/s). Writes F_hat (N), the innovation (m) and its NIS nu^2 / S, returns the
   feedforward F_hat / k_A (A). */
static ns_real ns_kalman_step(const ns_kalman_params *restrict p, ns_kalman_state *restrict s,
                              ns_real u, ns_real y, ns_real v_r, ns_real *restrict f_hat,
                              ns_real *restrict innovation, ns_real *restrict nis)
{{
    ns_real tmp[16];
    ns_real k[4];
    ns_real Rk, innov, S, v_pred{locals};
    const ns_real z = y / p->d[0];
    (void)v_r;
{body}    *f_hat = s->x[2] * p->d[2];
    *innovation = innov * p->d[0];
    *nis = innov * innov / S;
    return *f_hat / p->k_a;
}}
"""


def _sum(first: str, terms: list[str]) -> str:
    """``first + t0 + t1 + ...``: C adds left to right, as the kernel's ``acc +=``."""
    return " + ".join([first, *terms])


def _step_body(law_step: str) -> str:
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
        "    /* innovation z - H x, then R_k, S = H P H' + R_k, K = P H' / S (H = e0) */",
        "    innov = z - s->x[0];",
        "    v_pred = s->x[1] * p->d[1];",
        "    (void)v_pred;",
        law_step.rstrip("\n"),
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
    law = R_LAWS[law_kind]
    r = p[kk.P_R : kk.P_R + kk.N_SCHEDULE]
    if s0.size != kk.S_R + STATE_SIZE[law_kind](r) or np.any(s0[kk.S_R :] != 0.0):
        raise ValueError(
            f"the C export expects {law.name} R to keep {STATE_SIZE[law_kind](r)} values, zero "
            f"at rest; {type(compensator.r_schedule).__name__} packs "
            f"{s0[kk.S_R :].tolist()[:8]}...: update the C export"
        )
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
            *[lit(v) for v in law.values(r)],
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
        *_LAW_INIT.get(law_kind, lambda r: [])(r),
        "    }",
    ]
    adaptive = law_kind in (kk.COVARIANCE_MATCHING, kk.SAGE_HUSA)
    return CompensatorC(
        title=f"Kalman friction observer, {law.name} R",
        types=_TYPES.format(law=law.members, state=law.state(r)),
        param_member="ns_kalman_params kalman;",
        state_member="ns_kalman_state kalman;",
        functions=(_MAX if adaptive else "")
        + _FUNCTIONS.format(
            body=_step_body(law.step(r)),
            locals={kk.COVARIANCE_MATCHING: ", val", kk.SAGE_HUSA: ", val, dk, prev"}.get(
                law_kind, ""
            ),
        ),
        init="\n".join(lines) + "\n",
        step=(
            "    u_ff = ns_kalman_step(&c->p.kalman, &c->kalman, c->u_prev, y, v_r, &c->f_hat,\n"
            "                          &c->innovation, &c->nis);\n"
        ),
        uses_reference=law_kind == kk.REFERENCE_SCALED,
    )


#: the adaptive laws' max(a, b), as Python's: a unless b > a
_MAX = """\
static ns_real ns_max(ns_real a, ns_real b)
{
    return b > a ? b : a;
}

"""

#: the schedule's state at rest (``RSchedule.initial_state``: zeros)
_LAW_INIT: dict[int, Callable[[np.ndarray], list[str]]] = {
    kk.COVARIANCE_MATCHING: lambda r: [
        "        c->kalman.count = 0;",
        "        c->kalman.head = 0;",
        "        c->kalman.sum = NS_R(0.0);",
        "        c->kalman.r = NS_R(0.0);",
        f"        for (i = 0; i < {_window(r)}; ++i) {{",
        "            c->kalman.buf[i] = NS_R(0.0);",
        "        }",
    ],
    kk.SAGE_HUSA: lambda r: ["        c->kalman.k = 0.0;", "        c->kalman.r = NS_R(0.0);"],
}
