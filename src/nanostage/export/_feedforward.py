"""C emitter of the model-based feedforward (kinds ``"feedforward"`` and
``"feedforward+kalman"``), for the LuGre and GMS friction models.

The C mirrors :func:`nanostage.compensators._kernels.feedforward.feedforward_step`: the
nominal friction model advanced over the control period at the reference velocity (the
friction kernels' prescribed-velocity mode: ``friction/_kernels/lugre.py`` and
``gms.py``, the same operations in the same order as ``benchmarks/c_twin/plant.c``), plus
``m a_ref``, plus, for ``feedforward+kalman``, the Kalman observer of
:mod:`._kalman` on the residual. The other friction models (static, Dahl,
elasto-plastic) have no C form here and are refused.
"""

from __future__ import annotations

from ..compensators._kernels import feedforward as kf
from ..friction import _kernels as fk
from ._base import CompensatorC
from ._kalman import emit_kalman
from ._precision import Precision

_TYPES = """\
/* model feedforward: {model} friction at the reference velocity, + m a_ref */
typedef struct ns_ff_params {{
    ns_real k_a;        /* nominal force constant k_A (N/A) */
    ns_real mass;       /* nominal mass m (kg) */
    ns_real T;          /* control period (s) */
    ns_real inertia;    /* 1: feed m a_ref forward, 0: not */
    ns_real fp[{nfp}];     /* the friction model's packed parameters ({layout}) */
}} ns_ff_params;

typedef struct ns_ff_state {{
    ns_real f_prev;     /* F_model of the last period (N) */
    ns_real fs[{nfs}];     /* the friction model's state ({state}) */
}} ns_ff_state;
"""

_COMMON = """\
static ns_real ns_sgn(ns_real x)
{{
    if (x > NS_R(0.0)) {{
        return NS_R(1.0);
    }}
    if (x < NS_R(0.0)) {{
        return NS_R(-1.0);
    }}
    return NS_R(0.0);
}}

/* g(v) = Fc + (Fs - Fc) exp(-|v / vs|^delta), exponents 1 and 2 without pow */
static ns_real ns_stribeck_g(ns_real v, ns_real Fc, ns_real Fs, ns_real vs, ns_real delta)
{{
    ns_real r, e;
    if (Fs == Fc) {{
        return Fc;
    }}
    r = NS_FABS(v / vs);
    if (delta == NS_R(2.0)) {{
        e = r * r;
    }} else if (delta == NS_R(1.0)) {{
        e = r;
    }} else {{
        e = NS_POW(r, delta);
    }}
    return Fc + (Fs - Fc) * exp{sfx}(-e);
}}

"""

_LUGRE = """\
/* LuGre at held v over dt: z = z_ss + (z - z_ss) exp(-a dt), a = sigma0 |v| / g(v),
   z_ss = sgn(v) g(v) / sigma0; F = sigma0 z + sigma1 dz/dt + sigma2 v */
static ns_real ns_friction_step(const ns_real *p, ns_real *s, ns_real v, ns_real dt)
{{
    const ns_real sigma0 = p[0];
    ns_real z = s[0];
    const ns_real g = ns_stribeck_g(v, p[3], p[4], p[5], p[6]);
    const ns_real a = sigma0 * NS_FABS(v) / g;
    const ns_real z_ss = ns_sgn(v) * g / sigma0;
    ns_real zdot;
    z = z - (z_ss - z) * expm1{sfx}(-a * dt);
    s[0] = z;
    zdot = v - a * z;
    return sigma0 * z + p[1] * zdot + p[2] * v;
}}

"""

_GMS = """\
/* GMS at held v over dt, p = [N, Fc, Fs, vs, delta, C, sigma2, k.., alpha.., d..,
   alpha/k..], s = [z.., mode..]: every case computed and selected, as the kernel */
static ns_real ns_friction_step(const ns_real *p, ns_real *s, ns_real v, ns_real dt)
{{
    const int n = (int)p[0];
    const ns_real g = ns_stribeck_g(v, p[1], p[2], p[3], p[4]);
    const ns_real sv = ns_sgn(v);
    const int moving = sv != NS_R(0.0);
    const ns_real rate = p[5] / g;
    const ns_real decay = exp{sfx}(-rate * dt);
    const ns_real dz = v * dt;
    const ns_real *k = p + 7;
    const ns_real *d = p + 7 + 2 * n;
    const ns_real *alpha_over_k = p + 7 + 3 * n;
    ns_real *z = s;
    ns_real *mode = s + n;
    ns_real force = p[6] * v;
    int i;
    for (i = 0; i < n; ++i) {{
        const ns_real limit = alpha_over_k[i] * g;
        const ns_real zi = z[i];
        const ns_real mi = mode[i];
        const ns_real target = sv * limit;
        const ns_real gap = (zi - target) * decay;
        const ns_real z_slip = target + gap;
        const ns_real zd_slip = gap != NS_R(0.0) ? -rate * gap : NS_R(0.0);
        const int stick = (mi == NS_R(0.0)) | (mi == -sv);
        const ns_real z_free = zi + dz;
        const int reach = moving & (sv * z_free >= limit);
        const int beyond = moving & (sv * zi >= limit);
        const ns_real z_stick = beyond ? z_slip : (reach ? target : z_free);
        const ns_real zd_stick = beyond ? zd_slip : (reach ? NS_R(0.0) : v);
        const ns_real z_new = stick ? z_stick : (moving ? z_slip : zi);
        const ns_real zdot = stick ? zd_stick : (moving ? zd_slip : NS_R(0.0));
        z[i] = z_new;
        mode[i] = stick ? (reach ? sv : NS_R(0.0)) : mi;
        force += k[i] * z_new + d[i] * zdot;
    }}
    return force;
}}

"""

#: friction code -> (name, its C step, parameter layout, state layout)
MODELS = {
    fk.LUGRE: ("LuGre", _LUGRE, "sigma0, sigma1, sigma2, Fc, Fs, vs, delta", "z"),
    fk.GMS: ("GMS", _GMS, "N, Fc, Fs, vs, delta, C, sigma2, k, alpha, d, alpha/k", "z, mode"),
}


def emit_feedforward(compensator, precision: Precision) -> CompensatorC:
    """The feedforward's parameters and step as C, from its packed arrays.

    Parameters
    ----------
    compensator : ModelFeedforward or FeedforwardKalman
        The feedforward on the nominal stage's friction model.
    precision : Precision
        The arithmetic type.

    Returns
    -------
    CompensatorC
        The pieces.

    Raises
    ------
    ValueError
        If its friction model is neither LuGre nor GMS.
    """
    _, p, s0 = compensator.pack(0.0)
    code = int(p[kf.P_FCODE])
    if code not in MODELS:
        raise ValueError(
            f"the C export of the feedforward supports the LuGre and GMS friction models, "
            f"got {type(compensator.friction).__name__}"
        )
    name, step_fn, layout, state = MODELS[code]
    nfp, nfs = int(p[kf.P_NFP]), int(p[kf.P_NFS])
    fp = p[kf.P_FP : kf.P_FP + nfp]
    fs0 = s0[kf.S_FS : kf.S_FS + nfs]
    if s0[kf.S_FPREV] != 0.0:
        raise ValueError("ModelFeedforward.pack changed its layout: update the C export")
    lit, arr = precision.literal, precision.array
    observer = compensator.observer
    kal = emit_kalman(observer, precision) if observer is not None else None
    params = ", ".join(
        [lit(p[kf.P_KA]), lit(p[kf.P_MASS]), lit(p[kf.P_T]), lit(p[kf.P_INERTIA]), arr(fp)]
    )
    init = [
        "    {",
        f"        const ns_ff_params ff = {{{params}}};",
        f"        const ns_real fs_start[{nfs}] = {arr(fs0)};",
        "        int i;",
        "        c->p.ff = ff;",
        "        c->ff.f_prev = NS_R(0.0);",
        f"        for (i = 0; i < {nfs}; ++i) {{",
        "            c->ff.fs[i] = fs_start[i];",
        "        }",
        "    }",
    ]
    zero = lit(0.0)
    if kal is not None:
        filt = (
            "        /* the observer on the residual: input u - F_model,k-1 / k_A */\n"
            "        (void)ns_kalman_step(&c->p.kalman, &c->kalman,\n"
            "                             c->u_prev - c->ff.f_prev / c->p.ff.k_a, y, v_r, &f_res,\n"
            "                             &c->innovation, &c->nis);\n"
        )
    else:
        filt = f"        c->innovation = {zero};\n        c->nis = {zero};\n"
    step = (
        "    {\n"
        f"        ns_real f_model, f_res = {zero};\n"
        + filt
        + "        /* the model at the reference velocity over one period */\n"
        "        f_model = ns_friction_step(c->p.ff.fp, c->ff.fs, v_r, c->p.ff.T);\n"
        "        c->ff.f_prev = f_model;\n"
        "        c->f_hat = f_model + f_res;\n"
        "        /* i_ff = (F_model + F_res + m a_ref) / k_A */\n"
        "        u_ff = (f_model + f_res + c->p.ff.inertia * c->p.ff.mass * a_r) / c->p.ff.k_a;\n"
        "    }\n"
    )
    types = _TYPES.format(model=name, nfp=nfp, nfs=nfs, layout=layout, state=state)
    functions = _COMMON.format(sfx=precision.suffix) + step_fn.format(sfx=precision.suffix)
    param_member, state_member = "ns_ff_params ff;", "ns_ff_state ff;"
    title = f"model feedforward ({name} friction at the reference velocity, m a_ref)"
    if kal is not None:
        types = kal.types + "\n" + types
        functions = kal.functions + functions
        param_member += "\n    " + kal.param_member
        state_member += "\n    " + kal.state_member
        init += kal.init.rstrip("\n").split("\n")
        title += " + " + kal.title + " on the residual"
    return CompensatorC(
        title=title,
        types=types,
        param_member=param_member,
        state_member=state_member,
        functions=functions,
        init="\n".join(init) + "\n",
        step=step,
        uses_reference=True,
    )
