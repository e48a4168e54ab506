"""Test the hypotheses of issue 14 about the paper's PID-only results (docs/calibration.md).

H1  A PID-only error flat in frequency with a large phase lag is the signature of a
    proportional-dominated loop with weak integral action (lost motion ~ 2 F_s/(k_p k_A)):
    80 Hz with integral ratio 100 gives about 8 % and a small rise over frequency, 33 Hz
    with ratio 6 about 8 % but a large rise. Simulated on the default stage.
H2  A first structural mode at 150-400 Hz limits a plain PID to 30-50 Hz. Closed-loop
    poles of the linear loop (PID.for_stage, two-body mode seen by the interferometer,
    first-order Pade of the loop delay), highest stable crossover by bisection.
H3  The linear-move gain of the observer is capped by the sensor noise floor. The 10 mm
    move, PID alone and with the velocity-scaled R, with 0.3 nm of noise and without.
M   Why the calibrated stage misses the linear-move gain: the 10 mm move on the preset
    paper-calibrated as calibrated and with its break-away removed (static = Coulomb).
N   What the calibrated nonlinear gain does: the 0.5 Hz / 2000 nm sine, PID alone, on
    paper-calibrated with the nonlinear gain 0, 2 and as calibrated (limit-cycle verdict,
    NRMSE, share of the error's energy above 20 Hz and its peak frequency).

    .venv/bin/python examples/11_calibration_hypotheses.py [h1] [h2] [h3] [m] [n] [all]

Without arguments it runs H2 (closed-loop poles, a second); ``all`` runs every one (H1,
H3, M and N simulate: a few minutes on two shared cores).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from nanostage import PID, Stage
from nanostage.parallel import parallel_map
from nanostage.studies.calibration import PidDesign, measure_pid_facts
from nanostage.studies.controllers import Controller
from nanostage.studies.paper import data
from nanostage.studies.paper.runs import RunSpec, run_one


def h1() -> None:
    stage = Stage.default()
    fs = stage.friction.static_force if hasattr(stage.friction, "static_force") else 0.25
    print("H1: PID only on the default stage (NRMSE at 0.5 Hz / 2000 nm, spread over f)")
    for bw, ratio in ((80.0, 100.0), (33.0, 6.0), (80.0, 6.0)):
        design = PidDesign(bw, ratio)
        facts = measure_pid_facts(stage, design, linear_distance=1.5e-3, workers=2)
        pid = design.build(stage)
        lost = 2 * fs / (pid.kp * stage.force_constant) * 1e9
        spread = ", ".join(f"{s:.2f}" for s in facts["frequency_spread"].values())
        print(
            f"  {bw:g} Hz, ratio {ratio:g}: NRMSE {facts['headline_nrmse_percent']:.2f} %, "
            f"lag {facts['headline_phase_lag_deg']:.2f} deg, max/min over f {spread} "
            f"(1000..10000 nm); 2 Fs/(kp kA) = {lost:.0f} nm"
        )


def _two_body(stage: Stage, f_mode: float, zeta: float = 0.02, ratio: float = 0.2):
    """X2/F of FlexibleMode (issue 10): (c s + k) / (s^2 (m1 m2 s^2 + M (c s + k)))."""
    m = stage.mass
    m2, m1 = ratio * m, (1 - ratio) * m
    mu = m1 * m2 / m
    w = 2 * math.pi * f_mode
    k, c = w * w * mu, 2 * zeta * w * mu
    num = np.array([c, k])
    den = np.polymul([1.0, 0.0, 0.0], np.polyadd([m1 * m2, 0.0, 0.0], m * np.array([c, k])))
    return num, den


def _stable(stage: Stage, fc: float, f_mode: float | None, ratio: float, gain: float = 1.0) -> bool:
    try:
        pid = PID.for_stage(stage, fc, integral_ratio=ratio)
    except ValueError:
        return False
    wf = 2 * math.pi * pid.derivative_cutoff_hz
    # C(s) = kp + ki/s + kd s/(1 + s/wf) = N/D with D = s (1 + s/wf)
    nc = np.polyadd(np.polymul([pid.kp, pid.ki], [1 / wf, 1.0]), [pid.kd, 0.0, 0.0])
    dc = np.array([1 / wf, 1.0, 0.0])
    tau = stage.measurement_delay / stage.sensor_rate + 0.5 * stage.control_period
    nd, dd = np.array([-tau / 2, 1.0]), np.array([tau / 2, 1.0])  # Pade (1, 1)
    if f_mode is None:  # the rigid body: 1 / (m s^2)
        npl, dpl = np.array([1.0]), np.array([stage.mass, 0.0, 0.0])
    else:
        npl, dpl = _two_body(stage, f_mode)
    char = np.polyadd(
        np.polymul(np.polymul(dc, dpl), dd),
        gain * stage.force_constant * np.polymul(np.polymul(nc, npl), nd),
    )
    return bool(np.all(np.roots(char).real < 0))


def highest_stable_crossover(
    stage: Stage, f_mode: float | None, ratio: float = 6.0, gain: float = 1.0
) -> float:
    """Largest PID.for_stage crossover (Hz) whose loop, times ``gain``, is stable."""
    lo, hi = 5.0, 500.0
    if not _stable(stage, lo, f_mode, ratio, gain):
        return math.nan
    grid = np.geomspace(lo, hi, 200)
    ok = [_stable(stage, f, f_mode, ratio, gain) for f in grid]
    first_bad = next((i for i, v in enumerate(ok) if not v), None)
    if first_bad is None:
        return hi
    lo, hi = grid[first_bad - 1], grid[first_bad]
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(stage, mid, f_mode, ratio, gain) else (lo, mid)
    return lo


def h2() -> None:
    stage = Stage.default()
    print("H2: highest stable crossover with a first mode (zeta 0.02, m2/m 0.2, x2 measured)")
    for f_mode in (150.0, 250.0, 400.0):
        fc = highest_stable_crossover(stage, f_mode)
        fc6 = highest_stable_crossover(stage, f_mode, gain=2.0)
        print(
            f"  mode {f_mode:g} Hz: stable up to {fc:.1f} Hz ({fc / f_mode:.3f} of the mode), "
            f"with a 6 dB gain margin up to {fc6:.1f} Hz"
        )
    # the check on the rigid body alone: stable over the whole 5-500 Hz grid
    rigid = highest_stable_crossover(stage, None)
    print(f"  no mode: stable up to {rigid:.0f} Hz (the grid's end: 500 Hz)")


def _linear(job):
    stage, controller = job
    spec = RunSpec("linear", controller, 0.0, data.LINEAR_DISTANCE_M)
    from nanostage.compensators import ObserverConfig

    cfg, adapt = ObserverConfig.paper(), ObserverConfig.paper(True)
    o = run_one(spec, stage, stage, 80.0, cfg, adapt, 0)
    return o.nrmse_percent, o.rms_error_nm


def h3() -> None:
    print("H3: linear move NRMSE, PID alone / adaptive R, with and without sensor noise")
    base = Stage.default()
    quiet = base.replace(sensor_noise=0.0)
    jobs = [(s, c) for s in (base, quiet) for c in (Controller.PID, Controller.PID_KF_ADAPTIVE)]
    res = parallel_map(_linear, jobs, workers=2)
    for name, (pid, kf) in (("0.3 nm noise", res[0:2]), ("no noise", res[2:4])):
        print(
            f"  {name}: PID {pid[0]:.3g} % ({pid[1]:.3g} nm rms), adaptive R {kf[0]:.3g} % "
            f"({kf[1]:.3g} nm rms): ratio {pid[0] / kf[0]:.2f}x"
        )


def _calibrated_linear(job):
    from nanostage import presets
    from nanostage.compensators import ObserverConfig
    from nanostage.studies.calibration.search import build

    static_over_coulomb, controller = job
    _, pid = presets.load("paper-calibrated")
    values = presets.record("paper-calibrated")["values"]
    if static_over_coulomb is not None:
        values = {**values, "static_over_coulomb": static_over_coulomb}
    stage, _ = build(values)
    options = {k: v for k, v in pid.items() if k != "bandwidth_hz"}
    spec = RunSpec("linear", controller, 0.0, data.LINEAR_DISTANCE_M)
    cfg, adapt = ObserverConfig.paper(), ObserverConfig.paper(True)
    o = run_one(spec, stage, stage, pid["bandwidth_hz"], cfg, adapt, 0, options)
    return o.nrmse_percent, o.peak_error_nm, o.peak_to_reversal_s


def m() -> None:
    print("M: 10 mm move on paper-calibrated, PID alone / adaptive R")
    cases = (None, 1.0)
    jobs = [(c, k) for c in cases for k in (Controller.PID, Controller.PID_KF_ADAPTIVE)]
    res = parallel_map(_calibrated_linear, jobs, workers=2)
    for i, case in enumerate(cases):
        (pn, pp, pt), (kn, kp, _) = res[2 * i], res[2 * i + 1]
        name = "as calibrated" if case is None else f"static = {case:g} x Coulomb"
        print(
            f"  {name}: PID {pn:.3g} % (peak {pp:.0f} nm, {pt:.2f} s from a start/stop), "
            f"adaptive R {kn:.3g} % (peak {kp:.0f} nm): ratio {pn / kn:.2f}x"
        )


def _nonlinear_job(alpha):
    from nanostage import presets
    from nanostage.sim import simulate
    from nanostage.trajectory import sine

    stage, pid = presets.load("paper-calibrated")
    if alpha is not None:
        pid = {**pid, "nonlinear_gain": alpha}
    start = data.SINE_STARTUP_PERIODS / 0.5
    periods = data.SINE_STARTUP_PERIODS + data.SINE_EVALUATED_PERIODS
    ref = sine(2e-6, 0.5, periods / 0.5, stage.control_rate)
    r = simulate(stage, ref, PID.for_stage(stage, **pid), None, seed=0, metric_start=start)
    w = r.t >= start
    e = r.error[w] - r.error[w].mean()
    # energy of the error per frequency over the evaluated periods (Parseval on the rfft)
    power = np.abs(np.fft.rfft(e)) ** 2
    f = np.fft.rfftfreq(e.size, r.t[1] - r.t[0])
    high = f >= 20.0
    return (
        pid["nonlinear_gain"],
        r.limit_cycle,
        r.nrmse(start),
        float(power[high].sum() / power.sum()),
        float(f[high][np.argmax(power[high])]),
    )


def n() -> None:
    print("N: 0.5 Hz / 2000 nm sine on paper-calibrated, PID alone, by nonlinear gain")
    for alpha, cycle, nrmse, share, peak in parallel_map(
        _nonlinear_job, [0.0, 2.0, None], workers=2
    ):
        print(
            f"  nonlinear gain {alpha:.3g}: limit cycle {'yes' if cycle else 'no'}, NRMSE "
            f"{nrmse:.3g} %, {100 * share:.1f} % of the error energy above 20 Hz "
            f"(peak at {peak:.1f} Hz)"
        )


if __name__ == "__main__":
    chosen = sys.argv[1:] or ["h2"]
    if chosen == ["all"]:
        chosen = ["h1", "h2", "h3", "m", "n"]
    for name in chosen:
        {"h1": h1, "h2": h2, "h3": h3, "m": m, "n": n}[name]()
