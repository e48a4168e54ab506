"""C emitter of the linear observers (compensator kinds ``"dob"`` and ``"eso"``).

Both run :func:`nanostage.compensators._kernels.linear.linear_step`, one state-space form
``o_k = A o_{k-1} + b_u u_{k-1} + b_y (y_k - y_0)``, ``F_hat_k = c o_k``; the C is that
kernel with its loops unrolled in their order (C adds left to right, as the kernel's
``acc +=``), on the packed parameters (:meth:`DisturbanceObserver.pack`,
:meth:`ExtendedStateObserver.pack`): in float64 the same numbers as the loop, to the bit.
Every entry of ``A`` is kept, zeros included, so that the sums are the kernel's.
"""

from __future__ import annotations

import numpy as np

from ..compensators._kernels import linear as kl
from ._base import CompensatorC
from ._precision import Precision

_TYPES = """\
/* {title}: o_k = A o_k-1 + b_u u_k-1 + b_y (y_k - y_0), F_hat = c o_k */
typedef struct ns_linear_params {{
    ns_real A[{nn}];      /* transition, row-major */
    ns_real b_u[{n}];     /* input of the held command (per A) */
    ns_real b_y[{n}];     /* input of the position relative to y_0 (per m) */
    ns_real c[{n}];       /* F_hat = c o (N) */
    ns_real h[{n}];       /* one-step prediction of the sample h o + h_u u (m) */
    ns_real h_u;
    ns_real k_a;        /* the observer's nominal force constant k_A (N/A) */
}} ns_linear_params;

typedef struct ns_linear_state {{
    ns_real y0;         /* the run's first position sample (m) */
    ns_real o[{n}];       /* observer state */
}} ns_linear_state;
"""

_FUNCTIONS = """\
/* One period of the linear observer (the compiled loop's linear_step), unrolled: each sum
   is the kernel's loop written out in its order. Writes F_hat (N) and the innovation
   against the one-step prediction (m{no_pred}), returns the feedforward F_hat / k_A (A). */
static ns_real ns_linear_step(const ns_linear_params *restrict p, ns_linear_state *restrict s,
                              ns_real u, ns_real y, ns_real *restrict f_hat,
                              ns_real *restrict innovation)
{{
    ns_real w[{n}];
    const ns_real z = y - s->y0;
{body}    return *f_hat / p->k_a;
}}
"""

_TITLES = {
    "dob": "disturbance observer (binomial Q-filter)",
    "eso": "linear extended-state observer on [x, v, f]",
}


def _body(n: int, predicts: bool) -> str:
    """The statements of :func:`linear_step` for ``n`` states."""
    pred = " + ".join(["p->h_u * u", *(f"p->h[{i}] * s->o[{i}]" for i in range(n))])
    out = []
    if predicts:
        out.append(f"    const ns_real pred = {pred};")
    out.append("    /* o_k = A o_k-1 + b_u u + b_y z */")
    for i in range(n):
        terms = [f"p->b_u[{i}] * u", f"p->b_y[{i}] * z"]
        terms += [f"p->A[{n * i + j}] * s->o[{j}]" for j in range(n)]
        out.append(f"    w[{i}] = {' + '.join(terms)};")
    out += [f"    s->o[{i}] = w[{i}];" for i in range(n)]
    terms = " + ".join(["NS_R(0.0)", *(f"p->c[{i}] * w[{i}]" for i in range(n))])
    out.append(f"    *f_hat = {terms};")
    out.append("    *innovation = z - pred;" if predicts else "    *innovation = NS_R(0.0);")
    return "\n".join(out) + "\n"


def emit_linear(compensator, precision: Precision) -> CompensatorC:
    """A linear observer's parameters and step as C, from its packed arrays.

    Parameters
    ----------
    compensator : DisturbanceObserver or ExtendedStateObserver
        The observer (built on the nominal stage).
    precision : Precision
        The arithmetic type.

    Returns
    -------
    CompensatorC
        The pieces.
    """
    _, p, s0 = compensator.pack(0.0)
    n = int(p[kl.P_N])
    bu, by, c, h, size = kl.layout(n)
    if p.size != size or s0.size != 1 + 2 * n or np.any(s0 != 0.0):
        raise ValueError(
            f"{type(compensator).__name__}.pack changed its layout: update the C export"
        )
    predicts = p[kl.P_PRED] != 0.0
    arr = precision.array
    params = ",\n        ".join(
        [
            arr(p[kl.P_A : bu]),
            arr(p[bu:by]),
            arr(p[by:c]),
            arr(p[c:h]),
            arr(p[h:size]),
            precision.literal(p[kl.P_HU]),
            precision.literal(p[kl.P_KA]),
        ]
    )
    title = _TITLES.get(compensator.kind, compensator.kind)
    init = [
        "    {",
        f"        const ns_linear_params linear = {{\n        {params}}};",
        "        int i;",
        "        c->p.linear = linear;",
        "        /* pack(x0): positions relative to the first sample */",
        "        c->linear.y0 = (ns_real)x0;",
        f"        for (i = 0; i < {n}; ++i) {{",
        "            c->linear.o[i] = NS_R(0.0);",
        "        }",
        "    }",
    ]
    zero = precision.literal(0.0)
    return CompensatorC(
        title=f"{title} ({n} states)",
        types=_TYPES.format(title=title, n=n, nn=n * n),
        param_member="ns_linear_params linear;",
        state_member="ns_linear_state linear;",
        functions=_FUNCTIONS.format(
            n=n, body=_body(n, predicts), no_pred="" if predicts else "; 0: it has none"
        ),
        init="\n".join(init) + "\n",
        step=(
            "    u_ff = ns_linear_step(&c->p.linear, &c->linear, c->u_prev, y, &c->f_hat,\n"
            f"                          &c->innovation);\n    c->nis = {zero};\n"
        ),
    )
