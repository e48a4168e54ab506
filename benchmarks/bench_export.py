"""The exported C controller and the C twin of the loop, measured in one run.

1. Cycle time of ``ns_controller_step`` (exported PID + paper's observer, float64 and
   float32, ``cc -O2``, a separate translation unit as a user links it) over 100,000
   periods of a closed-loop trace of the headline run, best of 20; beside it the same
   controller half of the compiled loop in numba (the loop's own kernels,
   ``compensators._kernels.step`` + ``control._kernels.pid_step`` + DAC, in one njit loop
   over the same samples).
2. ``simulate`` against its C twin (``benchmarks/c_twin``: the exported controller and the
   plant kernels in C, one translation unit, ``cc -O2``), per simulated s, best of 7
   interleaved runs, wall and CPU time (the CPU time of the process is less disturbed by
   other processes on a shared machine), on the default stage (GMS with 16 elements,
   noise, one sample of delay), on the same stage without noise, and on a LuGre stage
   without noise or delay, all with the paper's observer. ``simulate`` is timed whole
   (validation, reference, loop, verdicts, result) and as its compiled loop alone
   (``Run.step``). Noise-free cases: the twin's trajectory is compared with
   ``simulate``'s. The twin's noise is xoshiro256+ with Marsaglia's polar method, not
   numpy's generator: noisy runs compare in cost only; there the float32 export runs in
   the same twin beside the float64 one (NRMSE, paper eq. 8, from t = 2 s).

3. The plant's floor on the default stage: the friction step alone along the headline
   run's velocity (each step's velocity tied to the previous force, as in the loop) and
   the loop's two normal draws per sensor sample, per simulated s. Any loop that runs
   this plant pays at least their sum: its inverse bounds the real-time factor.

Targets (issue 13): ``simulate`` <= 1.15x its twin on the default stage and on the LuGre
stage; one controller step in ns reported. Measured figures, before and after the loop's
changes, and what they mean: docs/export.md ("Cycle time and the C twin of the loop").
The script runs with one OpenBLAS thread (see below).

Run: ``.venv/bin/python benchmarks/bench_export.py``
"""

from __future__ import annotations

import os

# One BLAS thread, set before numpy loads: simulate's verdicts take dot products over the
# whole run, after which OpenBLAS leaves its worker thread spinning; that thread's CPU
# time (and on 2 cores its competition) lands on whatever is timed next: +50 % on the
# compiled loop timed right after a simulate call, measured on this machine.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine
from nanostage.compensators import _kernels as ck
from nanostage.control import _kernels as pk
from nanostage.export import generate_c
from nanostage.friction import LuGre
from nanostage.friction import _kernels as fk
from nanostage.metrics import nrmse
from nanostage.sim import _loop
from nanostage.sim._runner import prepare

HERE = Path(__file__).resolve().parent / "c_twin"
CFLAGS = ["-std=c99", "-O2"]
SIM_S = 20.0
REPEATS = 7


def best_of(func, repeat: int = 5) -> float:
    """Smallest wall time of ``repeat`` calls (s)."""
    return timed(func, repeat)[0]


def timed(func, repeat: int = 1) -> tuple[float, float]:
    """Smallest wall and CPU time (``time.process_time``) of ``repeat`` calls (s)."""
    wall = cpu = np.inf
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        func()
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    return wall, cpu


@njit(cache=True)
def controller_loop(code, cp, cs, pp, ps, u_max, lsb, i_max, ref, y, out):
    """The controller half of ``_loop.closed_loop`` over logged samples."""
    cout = np.zeros(ck.N_OUT)
    u = 0.0
    for k in range(ref.size):
        u_ff = ck.step(code, cp, cs, u, y[k], 0.0, 0.0, cout)
        u_cmd = pk.pid_step(pp, ps, ref[k] - y[k], u_ff, u_max)
        u = min(max(_loop.quantize(u_cmd, lsb), -i_max), i_max)
        out[k] = u


def export_to(folder: Path, stage: Stage, pid: PID, obs, precision: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in generate_c(stage, pid, obs, precision=precision).items():
        (folder / name).write_text(text)
    return folder


def cc(*args: str, flags: tuple[str, ...] = ()) -> None:
    subprocess.run(["cc", *CFLAGS, *flags, *args, "-lm"], check=True)


def controller_step(tmp: Path) -> None:
    stage = Stage.default()
    pid = PID.for_stage(stage)
    obs = KalmanFrictionObserver.paper(stage)
    run = simulate(stage, sine(2e-6, 0.5, 16.0, stage.control_rate), pid, obs, seed=0)
    r, y = run.reference, run.measured_position
    data = tmp / "samples.bin"
    np.concatenate(([r[0]], np.column_stack((r, y)).ravel())).tofile(data)
    print(f"controller step (PID + observer, constant R), {r.size} periods, best of 20")
    for prec, flags in (("float64", ()), ("float32", ()), ("float64", ("-march=native",))):
        gen = export_to(tmp / f"step_{prec}", stage, pid, obs, prec)
        exe = tmp / f"bench_step_{prec}{len(flags)}"
        source = (str(HERE / "bench_step.c"), str(gen / "nanostage_controller.c"))
        cc(f"-I{gen}", *source, "-o", str(exe), flags=flags)
        done = subprocess.run([str(exe), str(data), "20"], capture_output=True, text=True)
        ns, checksum, ns_cpu = done.stdout.split()
        print(
            f"  C -O2 {' '.join(flags):14s} {prec}: ns_controller_step {float(ns):6.1f} ns wall "
            f"| {float(ns_cpu):6.1f} ns CPU   (checksum {checksum})"
        )
    code, cp, cs0 = obs.pack(r[0])
    pp = pid.pack(stage.control_period)
    out = np.empty(r.size)
    args = (stage.current_lsb, stage.current_limit, r, y, out)

    def numba_run() -> None:
        controller_loop(code, cp, cs0.copy(), pp, np.zeros(pk.N_STATES), pid.output_limit, *args)

    numba_run()
    wall, cpu = timed(numba_run, 20)
    np.testing.assert_array_equal(out, run.current)
    print(
        f"  numba, the loop's kernels:                {wall / r.size * 1e9:6.1f} ns wall "
        f"| {cpu / r.size * 1e9:6.1f} ns CPU   (the trace's commands)"
    )


def lugre_stage() -> Stage:
    """The default stage on LuGre friction (its Coulomb, static, Stribeck and viscous
    values; 2 µm of bristle travel to Coulomb), without noise or delay."""
    d = Stage.default()
    g = d.friction
    friction = LuGre(
        bristle_stiffness=g.coulomb_force / 2e-6,
        bristle_damping=float(np.sqrt(g.coulomb_force / 2e-6)),
        viscous_coefficient=g.viscous_coefficient,
        coulomb_force=g.coulomb_force,
        static_force=g.static_force,
        stribeck_velocity=g.stribeck_velocity,
    )
    return d.replace(friction=friction, sensor_noise=0.0, force_noise=0.0, measurement_delay=0)


def twin_input(path: Path, stage: Stage, run, ref: np.ndarray, repeats: int) -> None:
    fr = stage.friction
    fp, fs = fr.pack(), fr.initial_state()
    head = [
        stage.mass,
        stage.force_constant,
        stage.current_limit,
        stage.current_lsb,
        stage.sensor_resolution,
        stage.sensor_noise,
        stage.force_noise,
        stage.offset_current,
        stage.ripple_amplitude,
        stage.ripple_period,
        stage.samples_per_control,
        stage.substeps,
        stage.measurement_delay,
        1.0 / stage.sensor_rate,
        run.limits[0],
        run.limits[1],
        0,
        repeats,
        fr.code,
        fp.size,
        fs.size,
        ref.size,
    ]
    np.concatenate((np.array(head, dtype=float), fp, fs, ref)).tofile(path)


def run_twin(tmp: Path, stage: Stage, pid: PID, obs, ref: np.ndarray, precision: str, repeats: int):
    """Build and run the twin; ``(best wall s, status, periods, trace)``."""
    run = prepare(stage, None, pid, obs, 0, ref.size, float(ref[0]), float(np.ptp(ref)))
    gen = export_to(tmp / f"twin_{precision}", stage, pid, obs, precision)
    exe = tmp / f"twin_{precision}.exe"
    cc(f"-I{gen}", f"-I{HERE}", str(HERE / "twin.c"), str(HERE / "plant.c"), "-o", str(exe))
    inp, trace = tmp / "twin_in.bin", tmp / "twin_trace.bin"
    twin_input(inp, stage, run, ref, repeats)
    done = subprocess.run(
        [str(exe), str(inp), str(trace)], capture_output=True, text=True, check=True
    )
    best, status, n, cpu = done.stdout.split()
    trace_rows = np.fromfile(trace).reshape(-1, _loop.N_TRACE)
    return (float(best), float(cpu)), int(status), int(n), trace_rows


def twin_case(tmp: Path, label: str, stage: Stage) -> None:
    tmp.mkdir(parents=True, exist_ok=True)
    pid = PID.for_stage(stage)
    obs = KalmanFrictionObserver.paper(stage)
    reference = sine(2e-6, 0.5, SIM_S, stage.control_rate)
    result = simulate(stage, reference, pid, obs)
    ref = result.reference

    def kernel() -> None:
        run = prepare(stage, reference, pid, obs, 0, ref.size, float(ref[0]), float(np.ptp(ref)))
        run.step(ref)

    # interleaved (simulate, its loop, the twin) x REPEATS, best of each: a machine under
    # load slows all three alike
    t_sim = t_kernel = t_twin = (np.inf, np.inf)
    for _ in range(REPEATS):
        t_sim = np.minimum(t_sim, timed(lambda: simulate(stage, reference, pid, obs)))
        t_kernel = np.minimum(t_kernel, timed(kernel))
        t, status, done, tr = run_twin(tmp, stage, pid, obs, ref, "float64", 1)
        t_twin = np.minimum(t_twin, t)
    sim_s = (ref.size - 1) / stage.control_rate
    print(
        f"{label} ({ref.size} periods, {sim_s:g} s simulated), per simulated s "
        "(wall s | CPU s of the process):"
    )
    rows = (
        ("simulate", t_sim, f"real-time factor {sim_s / t_sim[0]:.0f} wall"),
        ("compiled loop", t_kernel, "Run.step alone"),
        ("C twin -O2", t_twin, f"status {status}, {done} periods"),
    )
    for name, (wall, cpu), note in rows:
        print(f"  {name:15s} {wall / sim_s:9.3g} | {cpu / sim_s:9.3g}   ({note})")
    for name, t in (("simulate / twin", t_sim), ("loop / twin", t_kernel)):
        print(
            f"  {name:15s} {t[0] / t_twin[0]:8.2f}x | {t[1] / t_twin[1]:8.2f}x"
            + ("   (target <= 1.15x)" if name.startswith("simulate") else "")
        )
    if stage.sensor_noise == 0.0 and stage.force_noise == 0.0:
        signals = (
            result.reference,
            result.position,
            result.measured_position,
            result.velocity,
            result.current,
            result.friction,
            result.friction_estimate,
            result.innovation,
            result.nis,
        )
        dx = np.max(np.abs(tr[:, _loop.T_X] - result.position))
        same = np.array_equal(tr, np.column_stack(signals))
        print(f"  trajectories: max |x_twin - x| {dx:.3g} m, all 9 signals bit-identical: {same}")
    else:
        # the float32 controller in the same closed loop (same twin noise)
        _, _, _, tr32 = run_twin(tmp, stage, pid, obs, ref, "float32", 1)
        start = round(2.0 * stage.control_rate)  # from t = 2 s, the second period on
        e64 = nrmse(tr[start:, _loop.T_REF], tr[start:, _loop.T_Y])
        e32 = nrmse(tr32[start:, _loop.T_REF], tr32[start:, _loop.T_Y])
        dx = np.max(np.abs(tr32[:, _loop.T_X] - tr[:, _loop.T_X]))
        print(
            f"  float32 controller in the twin: NRMSE {e32:.4g} % vs {e64:.4g} % (float64), "
            f"max |x32 - x64| {dx * 1e9:.3g} nm"
        )


# compiled as the loop is (no reference counting, see sim/_loop._closed_loop)
@njit(cache=True, _nrt=False)
def friction_chain(code, fp, fs, velocity, dt, couple):
    """The plant's friction step over ``velocity`` (one per plant step), each step's
    velocity tied to the previous force by ``couple`` (1e-300: the value does not move,
    the data dependence stays), as the loop ties ``v`` to ``F``: a chain, not a batch."""
    f = 0.0
    for k in range(velocity.size):
        f = fk.step(code, fp, fs, velocity[k] + couple * f, np.inf, dt)
    return f


@njit(cache=True, _nrt=False)
def normal_draws(rng, n):
    """``n`` standard-normal draws from numpy's generator, as the loop takes them."""
    acc = 0.0
    for _ in range(n):
        acc += rng.standard_normal()
    return acc


def plant_floor(stage: Stage) -> None:
    """What the plant alone costs per simulated s: the friction step along the headline
    run's velocity, and the loop's two normal draws per sensor sample, each timed alone.
    The loop needs at least their sum (plus the observer, the PID and the sensor), so
    their sum bounds the real-time factor from above whatever the loop around them."""
    reference = sine(2e-6, 0.5, SIM_S, stage.control_rate)
    result = simulate(stage, reference, PID.for_stage(stage), KalmanFrictionObserver.paper(stage))
    steps_per_period = round(stage.sensor_rate / stage.control_rate) * stage.substeps
    velocity = np.repeat(result.velocity, steps_per_period)
    dt = 1.0 / (stage.sensor_rate * stage.substeps)
    friction = stage.friction
    fp = friction.pack()
    sim_s = velocity.size * dt
    draws = 2 * round(sim_s * stage.sensor_rate)

    def chain() -> None:
        friction_chain(friction.code, fp, friction.initial_state(), velocity, dt, 1e-300)

    rng = np.random.default_rng(0)
    chain()
    normal_draws(rng, 10)
    t_friction = timed(chain, REPEATS)[1] / sim_s
    t_draws = timed(lambda: normal_draws(rng, draws), REPEATS)[1] / sim_s
    floor = t_friction + t_draws
    per_step = t_friction * dt * 1e9
    print(f"the plant's floor on the default stage, CPU s per simulated s (best of {REPEATS}):")
    print(f"  friction step alone  {t_friction:9.3g}   ({per_step:.1f} ns per plant step)")
    per_draw = t_draws / (2 * stage.sensor_rate) * 1e9
    print(f"  2 normal draws/sample {t_draws:8.3g}   ({per_draw:.1f} ns per draw)")
    print(f"  sum                  {floor:9.3g}   real-time factor at most {1.0 / floor:.0f}")


def main() -> int:
    if shutil.which("cc") is None:
        print("no C compiler `cc`: nothing to measure")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        controller_step(tmp)
        d = Stage.default()
        twin_case(tmp / "a", "default stage (GMS 16 elements, noise, delay 1)", d)
        quiet = d.replace(sensor_noise=0.0, force_noise=0.0)
        twin_case(tmp / "b", "default stage without noise", quiet)
        twin_case(tmp / "c", "LuGre stage without noise or delay", lugre_stage())
    plant_floor(Stage.default())
    return 0


if __name__ == "__main__":
    sys.exit(main())
