"""One step of the Kalman friction observer alone, in ns, against a flat filter measured
in the same run (issue 13: "one observer step <= 50 ns").

For the paper's observer with constant R and with the velocity-scaled R (the adaptive
variant), over the 100,000 periods of a closed-loop trace of the headline run (its
``u_{k-1}``, ``y_k``, ``v_ref,k``), best of 15 interleaved rounds, wall and CPU time
(``time.process_time``; the CPU time is less disturbed by other processes):

- **flat reference**: a plain scalar 4-state filter written out in this file (the
  same equations in the same operation order as the kernel, ``P``'s 10 unique entries
  and ``x`` held in locals across the steps, ``F``, ``B``, ``Q`` loaded once): the floor
  a scalar filter reaches in numba, and the kernel's numbers to the bit (checked);
- **kf_step**: the plain form of the same filter (loops over 4x4 arrays; the offline
  filter and the smoother run it), to the bit the same numbers;
- **kalman_step**: the loop's observer step on its flat parameter and state arrays
  (``compensators._kernels.kalman.kalman_step``), called in an njit loop;
- **dispatch step**: the same through ``compensators._kernels.step`` (the dispatch on
  the compensator code that ``sim._loop.closed_loop`` calls);
- **controller**: the dispatch step + PID + DAC, the controller half of the loop
  (as ``bench_export.py`` part 1 measures it);
- **exported C**: ``ns_kalman_step`` of ``nanostage export-c`` (float64, ``cc -O2``, the
  generated source included in a small harness), its friction estimates compared with
  the kernel's bit for bit.

Then the observer's cost inside the compiled loop itself (``sim._loop.closed_loop``,
which runs without reference counting): the loop's time per control period with the
paper's observer minus the time with no compensator, on the default stage without noise
(20 s of the headline sine, ``Run.step`` alone, best of 7, CPU time). That difference
also holds the feedforward addition and the three traced columns the observer fills.

A last line counts the arguments for which ``pow(x, 2.0)`` differs from ``x * x``
(the velocity-scaled law's cost is its ``pow`` call).

Every variant's friction estimates are checked against the trace's
(``SimulationResult.friction_estimate``, the loop's own): the benchmark times the
computation the loop does.

Run: ``.venv/bin/python benchmarks/bench_observer.py``
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine
from nanostage.compensators import AdaptiveKalmanObserver
from nanostage.compensators import _kernels as ck
from nanostage.compensators._kernels import kalman as kk
from nanostage.control import _kernels as pk
from nanostage.export import generate_c
from nanostage.sim import _loop

ROUNDS = 15
SIM_S = 16.0  # 100,001 control periods at 6.25 kHz
TARGET_NS = 50.0

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "nanostage_controller.c"

/* usage: harness IN.bin OUT.bin REPEATS; IN: n, x0, then u[n], y[n], v_ref[n] (float64);
   prints the best wall and CPU ns per ns_kalman_step, writes the friction estimates */
static double ns_of(struct timespec a, struct timespec b, long n)
{
    return (1e9 * (double)(b.tv_sec - a.tv_sec) + (double)(b.tv_nsec - a.tv_nsec)) / n;
}

int main(int argc, char **argv)
{
    FILE *f;
    double head[2], *buf, *fh, best = 1e300, best_cpu = 1e300, innov, nis;
    long n, k, r, repeats;
    ns_controller c;
    if (argc != 4 || (f = fopen(argv[1], "rb")) == NULL || fread(head, 8, 2, f) != 2) {
        return 2;
    }
    n = (long)head[0];
    repeats = atol(argv[3]);
    buf = malloc(sizeof(double) * 3 * (size_t)n);
    fh = malloc(sizeof(double) * (size_t)n);
    if (buf == NULL || fh == NULL || (long)fread(buf, 8, 3 * (size_t)n, f) != 3 * n) {
        return 1;
    }
    fclose(f);
    for (r = 0; r < repeats; ++r) {
        struct timespec t0, t1, c0, c1;
        const double *u = buf, *y = buf + n, *v = buf + 2 * n;
        ns_controller_init_at(&c, head[1]);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
        for (k = 0; k < n; ++k) {
            (void)ns_kalman_step(&c.p.kalman, &c.kalman, u[k], y[k], v[k], &fh[k], &innov, &nis);
        }
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        best = ns_of(t0, t1, n) < best ? ns_of(t0, t1, n) : best;
        best_cpu = ns_of(c0, c1, n) < best_cpu ? ns_of(c0, c1, n) : best_cpu;
    }
    f = fopen(argv[2], "wb");
    if (f == NULL || (long)fwrite(fh, 8, (size_t)n, f) != n) {
        return 1;
    }
    fclose(f);
    printf("%.6g %.6g\n", best, best_cpu);
    return 0;
}
"""


# -- the loops timed --------------------------------------------------------------------
@njit(cache=True)
def kalman_loop(p, s, u, y, v, out):
    """``kalman_step`` over the samples; ``out[k]`` its friction estimate (N)."""
    cout = np.zeros(ck.N_OUT)
    for k in range(u.size):
        kk.kalman_step(p, s, u[k], y[k], v[k], cout)
        out[k] = cout[0]


@njit(cache=True)
def kf_loop(Fm, Bm, Qm, r, rs, d, x, P, u, y, v, out):
    """``kf_step`` (the plain form: loops over the 4x4 arrays) over the samples."""
    tmp = np.empty((kk.NX, kk.NX))
    for k in range(u.size):
        kk.kf_step(Fm, Bm, Qm, r, rs, d, x, P, u[k], y[k] / d[0], tmp, v[k])
        out[k] = x[kk.FR] * d[kk.FR]


@njit(cache=True)
def dispatch_loop(code, p, s, u, y, v, out):
    """``compensators._kernels.step`` (the loop's call) over the samples."""
    cout = np.zeros(ck.N_OUT)
    for k in range(u.size):
        ck.step(code, p, s, u[k], y[k], v[k], 0.0, cout)
        out[k] = cout[0]


@njit(cache=True)
def controller_loop(code, p, s, pp, ps, u_max, lsb, i_max, ref, y, v, out):
    """Dispatch step + PID + DAC (the controller half of ``sim._loop.closed_loop``), the
    command fed back; ``out[k]`` the friction estimate."""
    cout = np.zeros(ck.N_OUT)
    u = 0.0
    for k in range(ref.size):
        u_ff = ck.step(code, p, s, u, y[k], v[k], 0.0, cout)
        u_cmd = pk.pid_step(pp, ps, ref[k] - y[k], u_ff, u_max)
        u = min(max(_loop.quantize(u_cmd, lsb), -i_max), i_max)
        out[k] = cout[0]


@njit(cache=True)
def flat_loop(p, s, u, y, v, out):
    """The flat reference: the scaled filter on scalars, ``x`` and ``P`` (10 unique
    entries) in locals across the steps, parameters loaded once.

    The equations and their operation order are those of ``kalman_step`` (constant or
    velocity-scaled R, taken from ``p``), so the friction estimates agree to the bit:
    predict ``x = F x + B u``; ``T = F P``, ``P = T F' + Q`` (upper triangle; ``F``
    upper triangular); ``nu = z - x0``, ``S = P00 + R_k``, ``K = P e0 / S``,
    ``x += K nu``; Joseph ``P = (I - K e0') P (I - K e0')' + K R_k K'``.
    """
    o = kk.P_F
    f00, f01, f02, f03 = p[o], p[o + 1], p[o + 2], p[o + 3]
    f11, f12, f13 = p[o + 5], p[o + 6], p[o + 7]
    f22, f23, f33 = p[o + 10], p[o + 11], p[o + 15]
    b0, b1, b2, b3 = p[kk.P_B], p[kk.P_B + 1], p[kk.P_B + 2], p[kk.P_B + 3]
    o = kk.P_Q
    q00, q01, q02, q03 = p[o], p[o + 1], p[o + 2], p[o + 3]
    q11, q12, q13 = p[o + 5], p[o + 6], p[o + 7]
    q22, q23, q33 = p[o + 10], p[o + 11], p[o + 15]
    d0, d1, d2 = p[kk.P_D], p[kk.P_D + 1], p[kk.P_D + 2]
    o = kk.P_R
    velocity = p[o + kk.R_KIND] == kk.VELOCITY_SCALED
    r_base, r_vref, r_exp, r_max = (
        p[o + kk.R_BASE],
        p[o + kk.R_VREF],
        p[o + kk.R_EXP],
        p[o + kk.R_MAX],
    )
    x0, x1, x2, x3 = s[0], s[1], s[2], s[3]
    o = kk.S_P
    p00, p01, p02, p03 = s[o], s[o + 1], s[o + 2], s[o + 3]
    p11, p12, p13 = s[o + 5], s[o + 6], s[o + 7]
    p22, p23, p33 = s[o + 10], s[o + 11], s[o + 15]
    for k in range(u.size):
        uk = u[k]
        z = y[k] / d0
        # x = F x + B u
        x0 = b0 * uk + f00 * x0 + f01 * x1 + f02 * x2 + f03 * x3
        x1 = b1 * uk + f11 * x1 + f12 * x2 + f13 * x3
        x2 = b2 * uk + f22 * x2 + f23 * x3
        x3 = b3 * uk + f33 * x3
        # T = F P (the entries P = T F' reads)
        t00 = 0.0 + f00 * p00 + f01 * p01 + f02 * p02 + f03 * p03
        t01 = 0.0 + f00 * p01 + f01 * p11 + f02 * p12 + f03 * p13
        t02 = 0.0 + f00 * p02 + f01 * p12 + f02 * p22 + f03 * p23
        t03 = 0.0 + f00 * p03 + f01 * p13 + f02 * p23 + f03 * p33
        t11 = 0.0 + f11 * p11 + f12 * p12 + f13 * p13
        t12 = 0.0 + f11 * p12 + f12 * p22 + f13 * p23
        t13 = 0.0 + f11 * p13 + f12 * p23 + f13 * p33
        t22 = 0.0 + f22 * p22 + f23 * p23
        t23 = 0.0 + f22 * p23 + f23 * p33
        t33 = 0.0 + f33 * p33
        # P = T F' + Q
        p00 = q00 + t00 * f00 + t01 * f01 + t02 * f02 + t03 * f03
        p01 = q01 + t01 * f11 + t02 * f12 + t03 * f13
        p02 = q02 + t02 * f22 + t03 * f23
        p03 = q03 + t03 * f33
        p11 = q11 + t11 * f11 + t12 * f12 + t13 * f13
        p12 = q12 + t12 * f22 + t13 * f23
        p13 = q13 + t13 * f33
        p22 = q22 + t22 * f22 + t23 * f23
        p23 = q23 + t23 * f33
        p33 = q33 + t33 * f33
        nu = z - x0
        if velocity:
            rk = r_base * min(1.0 + (abs(x1 * d1) / r_vref) ** r_exp, r_max)
        else:
            rk = r_base
        sk = p00 + rk
        k0, k1, k2, k3 = p00 / sk, p01 / sk, p02 / sk, p03 / sk
        x0 += k0 * nu
        x1 += k1 * nu
        x2 += k2 * nu
        x3 += k3 * nu
        # A = (I - K e0') P, then P = A (I - K e0')' + K R_k K'
        a00, a01, a02, a03 = p00 - k0 * p00, p01 - k0 * p01, p02 - k0 * p02, p03 - k0 * p03
        a10, a11, a12, a13 = p01 - k1 * p00, p11 - k1 * p01, p12 - k1 * p02, p13 - k1 * p03
        a20, a22, a23 = p02 - k2 * p00, p22 - k2 * p02, p23 - k2 * p03
        a30, a33 = p03 - k3 * p00, p33 - k3 * p03
        p00 = a00 - a00 * k0 + k0 * rk * k0
        p01 = a01 - a00 * k1 + k0 * rk * k1
        p02 = a02 - a00 * k2 + k0 * rk * k2
        p03 = a03 - a00 * k3 + k0 * rk * k3
        p11 = a11 - a10 * k1 + k1 * rk * k1
        p12 = a12 - a10 * k2 + k1 * rk * k2
        p13 = a13 - a10 * k3 + k1 * rk * k3
        p22 = a22 - a20 * k2 + k2 * rk * k2
        p23 = a23 - a20 * k3 + k2 * rk * k3
        p33 = a33 - a30 * k3 + k3 * rk * k3
        out[k] = x2 * d2


@njit(cache=True)
def pow2_differs(x, exponent):
    """How many ``x`` have ``x ** exponent`` (libm ``pow``, as the velocity-scaled law
    calls it: the exponent a run-time value) != ``x * x`` (correctly rounded), for
    ``exponent = 2.0``."""
    n = 0
    for i in range(x.size):
        if x[i] ** exponent != x[i] * x[i]:
            n += 1
    return n


# -- timing -----------------------------------------------------------------------------
def timed(func) -> tuple[float, float]:
    """Wall and CPU time (s) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    func()
    return time.perf_counter() - t0, time.process_time() - c0


def build_harness(tmp: Path, stage: Stage, pid: PID, obs, name: str) -> Path:
    gen = tmp / name
    gen.mkdir()
    for fname, text in generate_c(stage, pid, obs).items():
        (gen / fname).write_text(text)
    (gen / "harness.c").write_text(HARNESS)
    exe = gen / "harness"
    subprocess.run(
        ["cc", "-std=c99", "-O2", f"-I{gen}", str(gen / "harness.c"), "-o", str(exe), "-lm"],
        check=True,
    )
    return exe


def case(tmp: Path, label: str, stage: Stage, pid: PID, obs) -> None:
    reference = sine(2e-6, 0.5, SIM_S, stage.control_rate)
    run = simulate(stage, reference, pid, obs, seed=0)
    n = run.current.size
    u = np.concatenate(([0.0], run.current[:-1]))  # u_{k-1}, 0 at rest before the run
    y = np.ascontiguousarray(run.measured_position)
    v = np.ascontiguousarray(reference.at(np.arange(n) / stage.control_rate)[1])
    ref = np.ascontiguousarray(run.reference)
    code, p, s0 = obs.pack(float(ref[0]))
    Fs, Bs, Qs, r, d = obs.packed()
    x0, P0 = obs.init()
    x0[0] += ref[0]
    rs0 = obs.r_schedule.initial_state()
    pp = pid.pack(stage.control_period)
    limits = (pid.output_limit, stage.current_lsb, stage.current_limit)
    # name: (the call filling its estimates, note); every one starts from the packed state
    variants = {
        "flat reference": (
            lambda o: flat_loop(p, s0.copy(), u, y, v, o),
            "in this file, scalars in registers",
        ),
        "kf_step": (
            lambda o: kf_loop(
                Fs, Bs, Qs, r, rs0.copy(), d, x0 / d, P0 / np.outer(d, d), u, y, v, o
            ),
            "the plain form (loops, 4x4 arrays)",
        ),
        "kalman_step": (
            lambda o: kalman_loop(p, s0.copy(), u, y, v, o),
            f"the loop's step, target <= {TARGET_NS:g} ns",
        ),
        "dispatch step": (
            lambda o: dispatch_loop(code, p, s0.copy(), u, y, v, o),
            "compensators._kernels.step",
        ),
        "controller": (
            lambda o: controller_loop(
                code, p, s0.copy(), pp, np.zeros(pk.N_STATES), *limits, ref, y, v, o
            ),
            "dispatch step + PID + DAC",
        ),
    }
    exe = build_harness(tmp, stage, pid, obs, label.split()[0])
    data, c_out = exe.parent / "in.bin", exe.parent / "out.bin"
    np.concatenate(([n, ref[0]], u, y, v)).tofile(data)

    def exported_c(o: np.ndarray) -> tuple[float, float]:
        done = subprocess.run(
            [str(exe), str(data), str(c_out), "3"], capture_output=True, text=True, check=True
        )
        o[:] = np.fromfile(c_out)
        wall, cpu = (float(t) * n * 1e-9 for t in done.stdout.split())
        return wall, cpu

    outs = {name: np.empty(n) for name in [*variants, "exported C"]}
    for name, (call, _) in variants.items():  # compile (or load from the cache), warm up
        call(outs[name])
    best = {name: (np.inf, np.inf) for name in outs}
    for _ in range(ROUNDS):
        for name, (call, _) in variants.items():
            best[name] = np.minimum(best[name], timed(lambda c=call, o=outs[name]: c(o)))
        best["exported C"] = np.minimum(best["exported C"], exported_c(outs["exported C"]))
    notes = {name: note for name, (_, note) in variants.items()}
    notes["exported C"] = "ns_kalman_step, cc -O2, float64"
    print(f"{label}: {n} steps, best of {ROUNDS}, per step: ns wall | ns CPU | ratio to the flat")
    flat = best["flat reference"]
    for name, (wall, cpu) in best.items():
        same = np.array_equal(outs[name], run.friction_estimate)
        print(
            f"  {name:15s} {wall / n * 1e9:6.1f} | {cpu / n * 1e9:6.1f} | "
            f"{wall / flat[0]:5.2f}x | {cpu / flat[1]:5.2f}x   {notes[name]:36s} "
            f"F_hat the loop's to the bit: {same}"
        )


def in_the_loop(stage: Stage, pid: PID, obs) -> None:
    """The observer's marginal cost per control period in the compiled loop."""
    from nanostage.sim._runner import prepare, reference_chunk

    quiet = stage.replace(sensor_noise=0.0, force_noise=0.0)
    ref = sine(2e-6, 0.5, 20.0, quiet.control_rate)
    r = reference_chunk(ref, quiet.control_rate, 0, ref.t.size)

    def best(comp) -> float:
        times = []
        for _ in range(7):
            run = prepare(quiet, ref, pid, comp, 0, r.size, float(r[0]), float(np.ptp(r)))
            c0 = time.process_time()
            run.step(r)
            times.append(time.process_time() - c0)
        return min(times) / r.size * 1e9

    best(None), best(obs)  # loaded from numba's cache, warmed
    none, with_obs = min(best(None) for _ in range(3)), min(best(obs) for _ in range(3))
    print(
        f"in the compiled loop (default stage without noise, {r.size} periods, CPU): "
        f"{none:.1f} ns/period with no compensator, {with_obs:.1f} with the paper's "
        f"observer: the observer costs {with_obs - none:.1f} ns a period there"
    )


def main() -> int:
    if shutil.which("cc") is None:
        print("no C compiler `cc`: nothing to measure")
        return 1
    stage = Stage.default()
    pid = PID.for_stage(stage)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        case(tmp, "constant R (paper)", stage, pid, KalmanFrictionObserver.paper(stage))
        case(
            tmp, "velocity-scaled R (adaptive)", stage, pid, AdaptiveKalmanObserver.for_stage(stage)
        )
    in_the_loop(stage, pid, KalmanFrictionObserver.paper(stage))
    # why the velocity-scaled law keeps its pow call for exponent 2
    x = np.random.default_rng(0).random(1_000_000) * 10.0
    print(
        f"pow(x, 2.0) != x * x for {pow2_differs(x, 2.0)} of {x.size} uniform x in [0, 10): "
        "the law keeps pow (x * x would change the adaptive runs' last bits)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
