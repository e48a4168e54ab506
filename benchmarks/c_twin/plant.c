/* Friction kernels of nanostage in C: friction/_kernels/common.py (sgn, stribeck_g),
   lugre.py (step_lugre) and gms.py (step_gms), the same operations in the same order. */
#include <math.h>

#include "plant.h"

static double sgn(double x)
{
    if (x > 0.0) {
        return 1.0;
    }
    if (x < 0.0) {
        return -1.0;
    }
    return 0.0;
}

/* g(v) = Fc + (Fs - Fc) exp(-|v / vs|^delta), exponents 1 and 2 without pow */
static double stribeck_g(double v, double Fc, double Fs, double vs, double delta)
{
    double r, e;
    if (Fs == Fc) {
        return Fc;
    }
    r = fabs(v / vs);
    if (delta == 2.0) {
        e = r * r;
    } else if (delta == 1.0) {
        e = r;
    } else {
        e = pow(r, delta);
    }
    return Fc + (Fs - Fc) * exp(-e);
}

/* LuGre, p = [sigma0, sigma1, sigma2, Fc, Fs, vs, delta], s = [z]: the exact solution
   of dz/dt = v - sigma0 |v| z / g(v) at held v */
double ns_step_lugre(const double *p, double *s, double v, double dt)
{
    const double sigma0 = p[0];
    double z = s[0];
    const double g = stribeck_g(v, p[3], p[4], p[5], p[6]);
    const double a = sigma0 * fabs(v) / g;
    const double z_ss = sgn(v) * g / sigma0;
    double zdot;
    z = z - (z_ss - z) * expm1(-a * dt);
    s[0] = z;
    zdot = v - a * z;
    return sigma0 * z + p[1] * zdot + p[2] * v;
}

/* GMS, p = [N, Fc, Fs, vs, delta, C, sigma2, k.., alpha.., d.., alpha/k..],
   s = [z.., mode.., dz/dt..]; every case computed and selected, as in the Python kernel,
   and the same two loops: the element updates, then the force summed in element order */
double ns_step_gms(const double *p, double *s, double v, double dt)
{
    const int n = (int)p[0];
    const double g = stribeck_g(v, p[1], p[2], p[3], p[4]);
    const double sv = sgn(v);
    const int moving = sv != 0.0;
    const double rate = p[5] / g;
    const double decay = exp(-rate * dt);
    const double dz = v * dt;
    const double *k = p + 7;
    const double *d = p + 7 + 2 * n;
    const double *alpha_over_k = p + 7 + 3 * n;
    double *z = s;
    double *mode = s + n;
    double *zd = s + 2 * n;
    double force;
    int i;
    for (i = 0; i < n; ++i) {
        const double limit = alpha_over_k[i] * g;
        const double zi = z[i];
        const double mi = mode[i];
        const double target = sv * limit;
        const double gap = (zi - target) * decay;
        const double z_slip = target + gap;
        const double zd_slip = gap != 0.0 ? -rate * gap : 0.0;
        const int stick = (mi == 0.0) | (mi == -sv);
        const double z_free = zi + dz;
        const int reach = moving & (sv * z_free >= limit);
        const int beyond = moving & (sv * zi >= limit);
        const double z_stick = beyond ? z_slip : (reach ? target : z_free);
        const double zd_stick = beyond ? zd_slip : (reach ? 0.0 : v);
        z[i] = stick ? z_stick : (moving ? z_slip : zi);
        zd[i] = stick ? zd_stick : (moving ? zd_slip : 0.0);
        mode[i] = stick ? (reach ? sv : 0.0) : mi;
    }
    force = p[6] * v;
    for (i = 0; i < n; ++i) {
        force += k[i] * z[i] + d[i] * zd[i];
    }
    return force;
}
