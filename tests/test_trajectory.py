"""Reference trajectories: jerk-limited moves against ruckig, sines against their closed form.

Oracles: ruckig 0.19 (Berscheid & Kroeger 2021), an independent time-optimal solver, for
durations, segment jerks and ``at_time`` states; the closed-form double-S durations of
Biagiotti & Melchiorri (2008, Sec. 3.4); exact Taylor propagation under constant jerk;
trapezoid and central-difference error bounds. All tests are pure NumPy (no kernels).

Agreement reached (2000 seeded random constraint sets, decades of range in every limit):
duration vs ruckig <= 6e-16 relative; samples vs ``ruckig.Trajectory.at_time`` within
5 eps (|D| + v_peak T) in position, 3 eps (v_peak + a_peak T) in velocity and
3 eps (a_peak + j_max T) in acceleration, i.e. a few roundings plus a time shift of a few
ulp(T); position <= 2e-15 |D|, velocity <= 5e-13 v_peak relative. The acceleration can
differ by up to 2e-5 a_peak in cases whose jerk phases last 1e-11 T: there a time
resolution of ulp(T) is a large fraction of the ramp, for ruckig as for us.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from ruckig import InputParameter, Result, Ruckig
from ruckig import Trajectory as RuckigTrajectory

from nanostage.trajectory import MAX_SAMPLES, Trajectory, point_to_point, sine

EPS = np.finfo(np.float64).eps
# the founding paper's long move: 10 mm at v_max 0.4 mm/s, a_max 2 mm/s^2, j_max 0.3 mm/s^3
PAPER_MOVE = dict(distance=1e-2, max_velocity=4e-4, max_acceleration=2e-3, max_jerk=3e-4)


def _ruckig(start: float, target: float, vm: float, am: float, jm: float) -> RuckigTrajectory:
    otg = Ruckig(1)
    inp = InputParameter(1)
    inp.current_position = [start]
    inp.target_position = [target]
    inp.max_velocity = [vm]
    inp.max_acceleration = [am]
    inp.max_jerk = [jm]
    traj = RuckigTrajectory(1)
    assert otg.calculate(inp, traj) == Result.Working
    return traj


def _ruckig_states(traj: RuckigTrajectory, t: np.ndarray) -> np.ndarray:
    # at_time(t) gives (p, v, a) lists; past the end it holds the final state
    return np.array([traj.at_time(min(float(tk), traj.duration)) for tk in t])[:, :, 0]


def _ruckig_switches(traj: RuckigTrajectory) -> np.ndarray:
    return np.cumsum(traj.profiles[0][0].t)


def _ruckig_jerk(traj: RuckigTrajectory, t: np.ndarray) -> np.ndarray:
    jerks = np.append(traj.profiles[0][0].j, 0.0)
    return jerks[np.searchsorted(_ruckig_switches(traj), t, side="right")]


def _random_case(rng: np.random.Generator) -> tuple[float, float, float, float]:
    vm = 10 ** rng.uniform(-6, -1)
    am = 10 ** rng.uniform(-5, 1)
    jm = 10 ** rng.uniform(-5, 3)
    distance = 10 ** rng.uniform(-9, -1) * rng.choice([-1.0, 1.0])
    return float(distance), float(vm), float(am), float(jm)


# --- point-to-point against ruckig over random constraint sets ----------------------------


def test_random_moves_match_ruckig_and_respect_every_limit():
    rng = np.random.default_rng(20240611)
    n_cases = 2000
    # which limits ruckig's profile reaches: (a_max reached, v_max reached)
    classes = {(a, v): 0 for a in (False, True) for v in (False, True)}
    for _ in range(n_cases):
        D, vm, am, jm = _random_case(rng)
        case = f"distance={D!r}, max_velocity={vm!r}, max_acceleration={am!r}, max_jerk={jm!r}"
        oracle = _ruckig(0.0, D, vm, am, jm)
        T = oracle.duration
        rate = float(rng.integers(200, 1000)) / T
        ref = point_to_point(D, vm, am, jm, rate)
        prof = oracle.profiles[0][0]
        classes[(prof.t[1] > 0.0, prof.t[3] > 0.0)] += 1

        # time-optimal: ruckig's duration
        assert abs(ref.duration - T) <= 1e-12 * T, f"{case}: {ref.duration!r} vs {T!r}"
        # limits, with a relative tolerance of a few roundings
        tol = 1 + 1e-12
        assert np.abs(ref.velocity).max() <= vm * tol, case
        assert np.abs(ref.acceleration).max() <= am * tol, case
        assert np.abs(ref.jerk).max() <= jm * tol, case
        # the exact peaks of v and a sit at switching instants, between samples
        _, v_sw, a_sw, _ = ref.at(_ruckig_switches(oracle))
        assert np.abs(v_sw).max() <= vm * tol, case
        assert np.abs(a_sw).max() <= am * tol, case
        # ends at rest exactly at the target, on a sample at or after the duration
        assert ref.t[-1] >= ref.duration > ref.t[-2], case
        assert (ref.position[-1], ref.velocity[-1], ref.acceleration[-1], ref.jerk[-1]) == (
            D,
            0.0,
            0.0,
            0.0,
        ), case
        assert ref.position[0] == 0.0 and ref.velocity[0] == 0.0, case
        # monotone one-way move, up to the rounding of the stored positions (each sample
        # sums <= 7 exactly-integrated segment states and a Horner cubic: < 32 ulp)
        step = np.sign(D) * np.diff(ref.position)
        assert step.min() >= -32 * EPS * abs(D), f"{case}: step {step.min()!r}"
        assert (np.sign(D) * ref.velocity).min() >= -32 * EPS * vm, case

        # states vs ruckig.at_time: a few roundings plus a time shift of a few ulp(T)
        R = _ruckig_states(oracle, ref.t)
        v_pk = float(np.max(np.abs(prof.v)))
        a_pk = float(np.max(np.abs(prof.a)))
        for name, got, want, scale, slope in (
            ("position", ref.position, R[:, 0], abs(D), v_pk),
            ("velocity", ref.velocity, R[:, 1], v_pk, a_pk),
            ("acceleration", ref.acceleration, R[:, 2], a_pk, jm),
        ):
            err = np.abs(got - want).max()
            bound = 16 * EPS * (scale + slope * T)
            assert err <= bound, f"{case}: {name} error {err!r} > {bound!r}"
        # exact piecewise-constant jerk: ruckig's segment jerk, away from the switches
        # (within 8 ulp(T) of an instant the segment is a matter of rounding)
        sw = _ruckig_switches(oracle)
        near = np.min(np.abs(ref.t[:, None] - sw[None, :]), axis=1) <= 8 * EPS * T
        wrong = (ref.jerk != _ruckig_jerk(oracle, ref.t)) & ~near
        assert not wrong.any(), f"{case}: jerk differs at t = {ref.t[wrong][:3]}"

    # the random set covers every regime, the degenerate ones included
    assert min(classes.values()) >= 100, classes


def test_paper_move_never_reaches_the_acceleration_limit():
    # v_max j_max = 1.2e-7 < a_max^2 = 4e-6: jerk phases of sqrt(v/j), peak a = sqrt(v j)
    vm, am, jm = (PAPER_MOVE[k] for k in ("max_velocity", "max_acceleration", "max_jerk"))
    D = PAPER_MOVE["distance"]
    ref = point_to_point(**PAPER_MOVE, rate=1000.0)
    oracle = _ruckig(0.0, D, vm, am, jm)
    # Biagiotti & Melchiorri eq. (3.30) case: T = D / v_max + 2 sqrt(v_max / j_max)
    T = D / vm + 2 * math.sqrt(vm / jm)
    assert ref.duration == pytest.approx(T, rel=1e-15)
    assert oracle.duration == pytest.approx(T, rel=1e-15)
    assert oracle.profiles[0][0].t[1] == 0.0  # ruckig: no constant-acceleration phase
    _, _, a_sw, _ = ref.at(_ruckig_switches(oracle))
    assert np.abs(a_sw).max() == pytest.approx(math.sqrt(vm * jm), rel=1e-14)
    assert np.abs(a_sw).max() < 0.2 * am


@pytest.mark.parametrize(
    ("distance", "vm", "am", "jm", "closed_form"),
    [
        # both limits reached: T = D/v + v/a + a/j
        (10.0, 2.0, 1.0, 1.0, 10.0 / 2.0 + 2.0 / 1.0 + 1.0 / 1.0),
        # v_max not reached, a_max reached (D >= 2 a^3/j^2): T = 2 Ta,
        # Ta = Tj/2 + sqrt(Tj^2/4 + D/a), Tj = a/j
        (4.0, 10.0, 1.0, 1.0, 2 * (0.5 + math.sqrt(0.25 + 4.0))),
        # too short for either limit: D = 2 j Tj^3, T = 4 Tj
        (1.0, 10.0, 1.0, 1.0, 4 * (1.0 / 2.0) ** (1 / 3)),
        # a_max unreachable because of the jerk (v j < a^2): T = D/v + 2 sqrt(v/j)
        (10.0, 1.0, 5.0, 1.0, 10.0 + 2.0),
        # same, negative distance
        (-10.0, 1.0, 5.0, 1.0, 10.0 + 2.0),
        # tiny distance (1 nm) with the paper's limits: neither limit reached
        (1e-9, 4e-4, 2e-3, 3e-4, 4 * (1e-9 / (2 * 3e-4)) ** (1 / 3)),
    ],
)
def test_degenerate_moves_have_the_closed_form_duration(distance, vm, am, jm, closed_form):
    ref = point_to_point(distance, vm, am, jm, rate=2000.0 / closed_form)
    oracle = _ruckig(0.0, distance, vm, am, jm)
    assert ref.duration == pytest.approx(closed_form, rel=1e-14)
    assert oracle.duration == pytest.approx(closed_form, rel=1e-14)
    assert ref.position[-1] == distance
    assert np.abs(ref.velocity).max() <= vm * (1 + 1e-12)
    assert np.abs(ref.acceleration).max() <= am * (1 + 1e-12)


def test_negative_distance_is_the_mirror_image():
    pos = point_to_point(3e-6, 1e-4, 1e-3, 1e-1, rate=5e3, dwell=0.1, return_trip=True)
    neg = point_to_point(-3e-6, 1e-4, 1e-3, 1e-1, rate=5e3, dwell=0.1, return_trip=True)
    assert neg.duration == pos.duration
    for name in ("t", "position", "velocity", "acceleration", "jerk"):
        want = getattr(pos, name) if name == "t" else -getattr(pos, name)
        np.testing.assert_array_equal(getattr(neg, name), want, err_msg=name)


# --- return trip, rests, speed ------------------------------------------------------------


def test_paper_return_trip_at_25_khz_is_fast_and_matches_ruckig_on_both_legs():
    vm, am, jm = (PAPER_MOVE[k] for k in ("max_velocity", "max_acceleration", "max_jerk"))
    D, dwell, rate = PAPER_MOVE["distance"], 5.0, 25e3
    elapsed = []
    for _ in range(2):
        t0 = time.perf_counter()
        ref = point_to_point(**PAPER_MOVE, rate=rate, dwell=dwell, return_trip=True)
        elapsed.append(time.perf_counter() - t0)
    assert ref.t.size > 1_400_000
    assert min(elapsed) < 1.0, f"{ref.t.size} samples took {min(elapsed):.3f} s"

    out = _ruckig(0.0, D, vm, am, jm)
    back = _ruckig(D, 0.0, vm, am, jm)
    T = out.duration
    assert ref.duration == pytest.approx(2 * T + dwell, rel=1e-15)
    # compare a strided subset of the 1.5 M samples with the two ruckig legs
    idx = np.arange(0, ref.t.size, 97)
    t = ref.t[idx]
    leg1, leg2 = t <= T, t >= T + dwell
    rest = (t > T + 1e-9) & (t < T + dwell - 1e-9)
    R1 = _ruckig_states(out, t[leg1])
    R2 = _ruckig_states(back, t[leg2] - (T + dwell))
    got = np.column_stack([ref.position, ref.velocity, ref.acceleration])[idx]
    scale = np.array([D, vm, math.sqrt(vm * jm)])
    assert np.all(np.abs(got[leg1] - R1) <= 1e-12 * scale)
    assert np.all(np.abs(got[leg2] - R2) <= 1e-12 * scale)
    assert np.all(got[rest] == [D, 0.0, 0.0])
    # back at rest exactly at 0
    assert (ref.position[-1], ref.velocity[-1], ref.acceleration[-1]) == (0.0, 0.0, 0.0)
    # the return leg is the outbound leg mirrored about D: x(t + T + dwell) = D - x(t)
    s = ref.t[ref.t <= T]
    x1, v1, _, _ = ref.at(s)
    x2, v2, _, _ = ref.at(s + T + dwell)
    np.testing.assert_allclose(x2, D - x1, rtol=0, atol=1e-14 * D)
    np.testing.assert_allclose(v2, -v1, rtol=0, atol=1e-12 * vm)


def test_rests_at_the_origin_and_at_the_target():
    kw = dict(distance=2e-6, max_velocity=1e-4, max_acceleration=1e-3, max_jerk=1e-1)
    rate = 1e4
    bare = point_to_point(**kw, rate=rate)
    T = bare.duration
    ref = point_to_point(**kw, rate=rate, dwell=0.05, return_trip=True, origin_dwell=0.02)
    assert ref.duration == pytest.approx(0.02 + T + 0.05 + T + 0.02, rel=1e-15)
    x, v, a, j = ref.at(np.array([0.0, 0.019, 0.02 + T + 0.001, 0.02 + T + 0.049]))
    np.testing.assert_array_equal(x, [0.0, 0.0, 2e-6, 2e-6])
    np.testing.assert_array_equal(np.abs(v) + np.abs(a) + np.abs(j), 0.0)
    x, _, _, _ = ref.at(np.array([2 * T + 0.07 + 0.001, ref.duration + 1.0]))
    np.testing.assert_array_equal(x, 0.0)
    # one way: dwell is the hold after arrival, origin_dwell the wait before the move
    one = point_to_point(**kw, rate=rate, dwell=0.05, origin_dwell=0.02)
    assert one.duration == pytest.approx(0.02 + T + 0.05, rel=1e-15)
    lead = one.t < 0.02
    assert np.all(one.position[lead] == 0.0) and np.all(one.jerk[lead] == 0.0)
    assert np.all(one.position[one.t > 0.02 + T + 1e-9] == 2e-6)


# --- internal consistency: v, a, j are the derivatives of x ------------------------------


def _move_with_switches():
    kw = dict(distance=-7e-6, max_velocity=2e-4, max_acceleration=4e-3, max_jerk=0.5)
    ref = point_to_point(**kw, rate=20e3, dwell=0.01, return_trip=True)
    o1 = _ruckig(0.0, kw["distance"], 2e-4, 4e-3, 0.5)
    T = o1.duration
    cs = _ruckig_switches(o1)
    switches = np.concatenate([[0.0], cs, [T + 0.01], T + 0.01 + cs])
    return ref, switches


def test_samples_obey_exact_constant_jerk_propagation():
    # between switches the jerk is constant, so Taylor to third order is exact:
    # x+ = x + v h + a h^2/2 + j h^3/6, v+ = v + a h + j h^2/2, a+ = a + j h
    ref, switches = _move_with_switches()
    h = np.diff(ref.t)
    x, v, a, j = ref.position, ref.velocity, ref.acceleration, ref.jerk
    lo, hi = ref.t[:-1], ref.t[1:]
    has_switch = np.zeros(h.size, dtype=bool)
    for s in switches:
        has_switch |= (lo <= s) & (s <= hi)
    assert has_switch.sum() <= 2 * switches.size  # only a handful of intervals
    dx = x[1:] - (x[:-1] + v[:-1] * h + a[:-1] * h**2 / 2 + j[:-1] * h**3 / 6)
    dv = v[1:] - (v[:-1] + a[:-1] * h + j[:-1] * h**2 / 2)
    da = a[1:] - (a[:-1] + j[:-1] * h)
    D, vm, am, jm = 7e-6, 2e-4, 4e-3, 0.5
    ok = ~has_switch
    assert np.abs(dx[ok]).max() <= 16 * EPS * D
    assert np.abs(dv[ok]).max() <= 16 * EPS * vm
    assert np.abs(da[ok]).max() <= 16 * EPS * am
    # across a switch the jerk jumps by at most 2 j_max: residuals <= 2 j_max h^k / k!
    sw = has_switch
    assert np.all(np.abs(dx[sw]) <= 2 * jm * h[sw] ** 3 / 6 + 16 * EPS * D)
    assert np.all(np.abs(dv[sw]) <= 2 * jm * h[sw] ** 2 / 2 + 16 * EPS * vm)
    assert np.all(np.abs(da[sw]) <= 2 * jm * h[sw] + 16 * EPS * am)


def test_trapezoid_integrals_of_the_derivatives_recover_the_signals():
    # x from v: v is piecewise quadratic (v'' = j constant between switches), so each
    # trapezoid step errs by exactly h^3 j / 12 and the running error is
    # h^2 (a(t) - a(0)) / 12 (Euler-Maclaurin), up to <= j_max h^3 / 6 per jerk switch.
    # v from a: a is piecewise linear, so the rule is exact except across a switch,
    # where it errs by <= |delta j| h^2 / 8 <= 2 j_max h^2 / 8.
    ref, switches = _move_with_switches()
    h = 1.0 / ref.rate
    D, jm = 7e-6, 0.5
    n_sw, n = switches.size, ref.t.size
    x_int = np.concatenate([[0.0], np.cumsum((ref.velocity[1:] + ref.velocity[:-1]) * h / 2)])
    v_int = np.concatenate(
        [[0.0], np.cumsum((ref.acceleration[1:] + ref.acceleration[:-1]) * h / 2)]
    )
    rounding = n * EPS * D
    err_x = x_int - ref.position - h**2 * ref.acceleration / 12
    assert np.abs(err_x).max() <= n_sw * jm * h**3 / 6 + rounding
    assert np.abs(h**2 * ref.acceleration / 12).max() > 100 * np.abs(err_x).max()
    assert np.abs(v_int - ref.velocity).max() <= n_sw * 2 * jm * h**2 / 8 + n * EPS * 2e-4


def test_at_reproduces_the_samples_and_ruckig_between_them():
    D, vm, am, jm = 5e-6, 1e-4, 2e-3, 1.0
    ref = point_to_point(D, vm, am, jm, rate=1e4)
    x, v, a, j = ref.at(ref.t)
    np.testing.assert_array_equal(x, ref.position)
    np.testing.assert_array_equal(v, ref.velocity)
    np.testing.assert_array_equal(a, ref.acceleration)
    np.testing.assert_array_equal(j, ref.jerk)
    oracle = _ruckig(0.0, D, vm, am, jm)
    t = np.random.default_rng(7).uniform(0.0, ref.duration, 500)
    x, v, a, _ = ref.at(t)
    R = _ruckig_states(oracle, t)
    np.testing.assert_allclose(x, R[:, 0], rtol=0, atol=1e-14 * D)
    np.testing.assert_allclose(v, R[:, 1], rtol=0, atol=1e-12 * vm)
    np.testing.assert_allclose(a, R[:, 2], rtol=0, atol=1e-10 * am)
    # before the start: at rest at 0; scalar input gives 0-d output
    x0, v0, a0, j0 = ref.at(-1.0)
    assert x0.shape == () and (float(x0), float(v0), float(a0), float(j0)) == (0, 0, 0, 0)


# --- sine --------------------------------------------------------------------------------


@pytest.mark.parametrize("frequency", [0.5, 1.0, 1.5])
@pytest.mark.parametrize("amplitude", [1e-6, 5e-6, 1e-5])
def test_sine_closed_form_and_central_differences(amplitude, frequency):
    # the paper's grid: f in {0.5, 1, 1.5} Hz, a in 1000..10000 nm
    rate = 2000.0
    ref = sine(amplitude, frequency, duration=4.0, rate=rate)
    w = 2 * np.pi * frequency
    n = 8000
    np.testing.assert_array_equal(ref.t, np.arange(n) / rate)
    assert ref.duration == 4.0 and ref.rate == rate
    np.testing.assert_allclose(ref.position, amplitude * np.sin(w * ref.t), rtol=0, atol=0)
    # central difference error <= h^2/6 max|f'''|: a w^(k+3) for the k-th derivative
    # (plus the rounding of the difference, ~eps |f| / h)
    h = 1.0 / rate
    for k, (f, df) in enumerate(
        [
            (ref.position, ref.velocity),
            (ref.velocity, ref.acceleration),
            (ref.acceleration, ref.jerk),
        ]
    ):
        num = (f[2:] - f[:-2]) / (2 * h)
        bound = h**2 / 6 * amplitude * w ** (k + 3) + 4 * EPS * amplitude * w**k / h
        err = np.abs(num - df[1:-1]).max()
        assert err <= bound, f"derivative {k + 1}: {err!r} > {bound!r}"
        assert err >= 0.5 * h**2 / 6 * amplitude * w ** (k + 3)  # the bound is tight
    assert np.abs(ref.velocity).max() <= amplitude * w
    assert ref.velocity[0] == pytest.approx(amplitude * w, rel=1e-15)


def test_sine_is_sampled_half_open_and_at_is_the_closed_form():
    ref = sine(1e-6, 1.0, duration=1.0, rate=100.0)
    assert ref.t.size == 100 and ref.t[-1] == 0.99 and ref.duration == 1.0
    # round(duration * rate) samples; duration reported as n / rate
    odd = sine(1e-6, 1.0, duration=1.0049, rate=100.0)
    assert odd.t.size == 100 and odd.duration == 1.0
    x, _, _, j = ref.at(np.array([0.25, 1.25]))
    np.testing.assert_allclose(x, [1e-6, 1e-6], rtol=1e-15)
    np.testing.assert_allclose(j, [0.0, 0.0], atol=1e-18)


# --- the Trajectory object ---------------------------------------------------------------


def test_trajectory_validates_its_arrays():
    t = np.arange(4) / 10.0
    z = np.zeros(4)
    ok = Trajectory(t, z, z, z, z, duration=0.3, rate=10.0)
    assert len(ok) == 4
    with pytest.raises(ValueError, match=r"jerk must have the length of t \(4\), got 3"):
        Trajectory(t, z, z, z, z[:3], duration=0.3, rate=10.0)
    with pytest.raises(ValueError, match="velocity must hold only finite values"):
        Trajectory(t, z, np.array([0, np.nan, 0, 0]), z, z, duration=0.3, rate=10.0)
    with pytest.raises(ValueError, match="t must be strictly increasing"):
        Trajectory(t[::-1], z, z, z, z, duration=0.3, rate=10.0)
    with pytest.raises(ValueError, match="position must be a 1-D array"):
        Trajectory(t, np.zeros((4, 1)), z, z, z, duration=0.3, rate=10.0)
    with pytest.raises(ValueError, match="duration must be > 0 s, got -1"):
        Trajectory(t, z, z, z, z, duration=-1.0, rate=10.0)
    with pytest.raises(ValueError, match="rate must be > 0 Hz"):
        Trajectory(t, z, z, z, z, duration=0.3, rate=0.0)
    with pytest.raises(ValueError, match="evaluator must be callable"):
        Trajectory(t, z, z, z, z, duration=0.3, rate=10.0, evaluator=3)
    # without an evaluator, at() interpolates linearly between samples
    lin = Trajectory(t, t * 2, z + 2, z, z, duration=0.3, rate=10.0)
    x, v, _, _ = lin.at(np.array([0.05, 0.25]))
    np.testing.assert_allclose(x, [0.1, 0.5])
    np.testing.assert_allclose(v, [2.0, 2.0])


def test_plot_draws_the_four_signals_and_returns_the_figure():
    import matplotlib.pyplot as plt

    ref = point_to_point(1e-6, 1e-4, 1e-3, 1e-1, rate=1e3)
    fig = ref.plot()
    try:
        axes = fig.get_axes()
        assert len(axes) == 4
        np.testing.assert_array_equal(axes[2].lines[0].get_ydata(), ref.acceleration)
        assert axes[3].get_xlabel() == "time (s)"
    finally:
        plt.close(fig)
    with pytest.raises(ValueError, match="axes must hold 4 axes"):
        ref.plot(axes=[None])


# --- bad input ---------------------------------------------------------------------------

P2P = dict(PAPER_MOVE, rate=1000.0)
SINE = dict(amplitude=1e-6, frequency=1.0, duration=2.0, rate=1000.0)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("distance", 0.0, r"distance must be != 0 m, got 0\.0"),
        ("distance", math.nan, "distance must be a finite number m, got nan"),
        ("distance", math.inf, "distance must be a finite number m, got inf"),
        ("max_velocity", 0.0, r"max_velocity must be > 0 m/s, got 0\.0"),
        ("max_velocity", -1.0, "max_velocity must be > 0 m/s"),
        ("max_acceleration", math.nan, "max_acceleration must be a finite number"),
        ("max_acceleration", -2e-3, r"max_acceleration must be > 0 m/s\^2"),
        ("max_jerk", math.inf, "max_jerk must be a finite number"),
        ("max_jerk", 0.0, r"max_jerk must be > 0 m/s\^3"),
        ("rate", 0.0, "rate must be > 0 Hz"),
        ("rate", "fast", "rate must be a finite number Hz, got 'fast'"),
        ("dwell", -1.0, "dwell must be >= 0 s, got -1.0"),
        ("dwell", math.nan, "dwell must be a finite number"),
        ("origin_dwell", -0.5, "origin_dwell must be >= 0 s"),
        ("return_trip", "yes", "return_trip must be True or False"),
    ],
)
def test_point_to_point_refuses_bad_input(field, value, message):
    with pytest.raises(ValueError, match=message):
        point_to_point(**{**P2P, field: value})


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("amplitude", 0.0, "amplitude must be > 0 m"),
        ("amplitude", math.nan, "amplitude must be a finite number"),
        ("frequency", 0.0, r"frequency must be in \(0, 500\) Hz, got 0\.0"),
        ("frequency", 500.0, r"frequency must be in \(0, 500\) Hz, got 500\.0"),  # Nyquist
        ("frequency", -1.0, r"frequency must be in \(0, 500\) Hz"),
        ("duration", -2.0, "duration must be > 0 s"),
        ("duration", math.inf, "duration must be a finite number"),
        ("duration", 1e-3, "duration must give at least 2 samples"),
        ("rate", -1.0, "rate must be > 0 Hz"),
        ("rate", math.nan, "rate must be a finite number"),
    ],
)
def test_sine_refuses_bad_input(field, value, message):
    with pytest.raises(ValueError, match=message):
        sine(**{**SINE, field: value})


def test_absurd_sample_counts_are_refused_before_allocating():
    # 4e6 samples: 5 arrays of 32 MB, inside the 500 MB of any run (docs/simulation.md)
    assert MAX_SAMPLES == 4 * 10**6
    with pytest.raises(ValueError, match=r"sine would need 1e\+09 samples"):
        sine(1e-6, 1.0, duration=1e5, rate=1e4)
    # a 1 m move at 1 nm/s lasts 1e9 s
    with pytest.raises(ValueError, match=r"point_to_point would need .* samples"):
        point_to_point(1.0, 1e-9, 1.0, 1.0, rate=1.0)
    # limits outside the physical ranges are refused by name before any arithmetic
    with pytest.raises(ValueError, match=r"\|distance\| must be in \[1e-12, 1000\] m"):
        point_to_point(1e300, 1e-3, 1.0, 1.0, rate=1.0)
    with pytest.raises(ValueError, match=r"max_velocity must be in \[1e-12, 1000\] m/s"):
        point_to_point(1e-3, 1e-300, 1.0, 1.0, rate=1.0)
    # the jerk whose square underflows (it gave ZeroDivisionError)
    with pytest.raises(ValueError, match=r"max_jerk must be in \[1e-12, 1e\+09\] m/s\^3"):
        point_to_point(1e-2, 4e-4, 2e-3, 1e-309, rate=1.0)
    with pytest.raises(ValueError, match=r"amplitude must be in \[1e-12, 1000\] m"):
        sine(1e-300, 1.0, duration=1.0, rate=100.0)
