"""Friction estimation over logs (nanostage.identify.estimate) and ``nanostage estimate``.

Synthetic logs come from the exact zero-order-hold samples of ``m dv/dt = u - F`` with
the force and the friction held over each period (closed form, the observer's own model
class), so the true friction of every sample is known. Independent references: that
truth; the generating process noise for the maximum-likelihood tuning; the invariance of
the estimate under ``force = k_A * current``.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from nanostage import estimate as estimate_fn
from nanostage.cli import main
from nanostage.identify import position_noise_std, position_resolution, tune_observer
from nanostage.io import Log, load_log


def zoh(m, T):
    """Closed-form ZOH of ``d/dt [x, v] = [v, (u - F)/m]`` with ``u - F`` held."""
    return np.array([[1.0, T], [0.0, 1.0]]), np.array([T**2 / (2 * m), T / m])


def simulate(m, T, force, friction_of_v, *, q=0.0, noise=0.0, seed=0):
    """Position samples and the friction held over each period (``F_k = f(v_k)``)."""
    A, b = zoh(m, T)
    rng = np.random.default_rng(seed)
    s = np.zeros(2)
    x, fr = np.empty(force.size), np.empty(force.size)
    for k in range(force.size):
        x[k] = s[0]
        fr[k] = friction_of_v(s[1])
        s = A @ s + b * (force[k] - fr[k])
    x = x + noise * rng.standard_normal(x.size)
    if q > 0:
        x = q * np.round(x / q)
    return x, fr


def sliding_log(n=4000, q=5e-8, seed=0):
    m, T = 2.0, 1e-3
    t = np.arange(n) * T
    force = 5.0 * np.sin(2 * np.pi * 1.0 * t)

    def friction(v):
        return 1.0 * np.tanh(v / 2e-3) + 3.0 * v

    x, fr = simulate(m, T, force, friction, q=q, seed=seed)
    return Log(time=t, position=x, force=force), fr, m


def test_position_resolution_and_noise_rules():
    rng = np.random.default_rng(1)
    walk = np.cumsum(rng.integers(-3, 4, 20_000)) * 5e-8 + 1.234e-3
    assert position_resolution(walk) == pytest.approx(5e-8, rel=1e-6)
    assert position_resolution(walk + 1e-9 * rng.standard_normal(walk.size)) == 0.0
    smooth = 1e-3 * np.sin(np.linspace(0, 20, 20_000))
    # white noise: var(diff^4) = 70 sigma^2; achieved ~1 % at 20,000 samples
    sigma = position_noise_std(smooth + 1e-8 * rng.standard_normal(smooth.size))
    assert sigma == pytest.approx(1e-8, rel=0.05)


def test_maximum_likelihood_recovers_the_generating_friction_noise():
    """Data made by the observer's own model (friction a random walk with per-step
    variance Q_F, white position noise): the tuning's Q_F is the generating one."""
    m, T, n = 2.0, 1e-3, 6000
    rng = np.random.default_rng(4)
    q_true, sigma = 1e-2, 2e-7
    friction = np.cumsum(np.sqrt(q_true) * rng.standard_normal(n))
    force = 4.0 * np.sin(2 * np.pi * 0.7 * np.arange(n) * T) + friction.mean()
    it = iter(friction)
    x, _ = simulate(m, T, force, lambda v: next(it), noise=sigma, seed=5)
    tuning = tune_observer(Log(time=np.arange(n) * T, position=x, force=force), m)
    assert tuning.config.R == pytest.approx(sigma**2, rel=0.1)
    # achieved: Q_F/Q_true = 1.009, R/sigma^2 = 0.96 (one seed; the ML spread is ~10 %)
    assert tuning.config.Q[2] == pytest.approx(q_true, rel=0.5)
    assert not tuning.at_bound


def test_estimate_tracks_known_friction_and_smoother_beats_filter():
    log, fr, m = sliding_log()
    est = estimate_fn(log, m)
    sl = slice(100, None)
    e_f = np.sqrt(np.mean((est.friction_filtered[sl] - fr[sl]) ** 2))
    e_s = np.sqrt(np.mean((est.friction_smoothed[sl] - fr[sl]) ** 2))
    # achieved: filter 0.088 N, smoother 0.019 N RMS on a 1 N Coulomb force (50 nm encoder)
    assert e_s < e_f
    assert e_s < 0.1
    assert est.tuning is not None and est.tuning.resolution == pytest.approx(5e-8, rel=1e-6)
    assert est.reversals().size == 7  # a 1 Hz force over 4 s: velocity reverses 7 times
    assert est.constant_velocity().sum() < log.n_samples


def test_current_log_gives_the_force_log_estimate():
    log, _, m = sliding_log(n=1500)
    k = 4.0
    as_current = Log(time=log.time, position=log.position, current=log.force / k)
    a = estimate_fn(log, m)
    b = estimate_fn(as_current, m, force_constant=k)
    assert np.allclose(b.friction_smoothed, a.friction_smoothed, rtol=1e-7, atol=1e-9)
    assert np.allclose(b.applied_force, log.force, rtol=1e-15)


def test_csv_columns_round_trip(tmp_path):
    log, _, m = sliding_log(n=800)
    est = estimate_fn(log, m)
    est.write_csv(tmp_path / "estimate.csv")
    data = np.genfromtxt(tmp_path / "estimate.csv", delimiter=",", names=True)
    assert data.size == 800
    assert np.allclose(data["friction_smoothed_n"], est.friction_smoothed, rtol=1e-9, atol=1e-12)
    assert np.allclose(data["t_s"], log.time, rtol=1e-9)
    frame = est.to_frame()
    assert list(frame.columns) == list(est.columns())


def test_bad_arguments():
    log, _, m = sliding_log(n=300)
    with pytest.raises(ValueError, match="force_constant applies to a current log"):
        estimate_fn(log, m, force_constant=2.0)
    cur = Log(time=log.time, position=log.position, current=log.force)
    with pytest.raises(ValueError, match=r"force_constant \(N/A\) is required"):
        estimate_fn(cur, m)
    with pytest.raises(ValueError, match="mass must be > 0 kg"):
        estimate_fn(log, -1.0)


# -- command line ----------------------------------------------------------------------
def write_log_csv(path, log):
    cols = np.column_stack([log.time, log.position * 1e9, log.force])
    np.savetxt(path, cols, delimiter=",", header="t,pos_nm,force", comments="", fmt="%.12g")
    return path


def test_cli_estimate_writes_csv_plots_and_observer_toml(tmp_path):
    log, _, m = sliding_log(n=1500)
    path = write_log_csv(tmp_path / "log.csv", log)
    out = tmp_path / "est"
    argv = [
        "estimate",
        str(path),
        "--position-column",
        "pos_nm",
        "--position-unit",
        "nm",
        "--mass",
        str(m),
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    for name in (
        "estimate.csv",
        "summary.json",
        "observer.toml",
        "stribeck.png",
        "presliding.png",
        "friction_time.png",
    ):
        assert (out / name).stat().st_size > 0, name
    assert not list(out.glob(".*"))
    # the written tuning reproduces the estimate through --observer-config
    out2 = tmp_path / "est2"
    assert main([*argv[:-1], str(out2), "--observer-config", str(out / "observer.toml")]) == 0
    a = np.genfromtxt(out / "estimate.csv", delimiter=",", names=True)
    b = np.genfromtxt(out2 / "estimate.csv", delimiter=",", names=True)
    assert np.allclose(a["friction_smoothed_n"], b["friction_smoothed_n"], rtol=1e-8, atol=1e-9)
    assert load_log(path, position_column="pos_nm", position_unit="nm").n_samples == 1500


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *args], capture_output=True, text=True
    )


@pytest.mark.parametrize(
    ("extra", "content", "needle"),
    [
        (["--position-column", "x"], None, "no column 'x' for position"),
        ([], "nan", "NaN in column 'position' at row 3"),
        (["--force-constant", "3"], None, "--force-constant applies to a current log"),
        (["--current-column", "force"], None, "--force-constant (N/A) is required"),
        (["--mass", "-1"], None, "--mass"),
        (["--position-unit", "inch"], None, "--position-unit"),
        (["--force-column", "force", "--current-column", "force"], None, "not allowed with"),
    ],
)
def test_cli_bad_input_exits_2_in_one_line_and_writes_nothing(tmp_path, extra, content, needle):
    path = tmp_path / "log.csv"
    rows = ["t,position,force"] + [f"{k * 1e-3},{k * 1e-6},{1.0}" for k in range(50)]
    if content:
        rows[3] = f"0.002,{content},1.0"
    path.write_text("\n".join(rows) + "\n")
    out = tmp_path / "never"
    argv = ["estimate", str(path), "--mass", "2", "--out", str(out), *extra]
    proc = _run(*argv)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
