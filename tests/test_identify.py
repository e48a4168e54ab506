"""Identification (nanostage.identify) and ``nanostage identify``.

Independent references: closed-form kinematics (a multi-sine position with its exact
derivatives) and the exact force of ``tau = M ddq + Fv dq + Fc sign(dq) + offset``; the
models' own outputs (``steady_state``, ``response``) used as data with known parameters
(a fit must return them); a Monte Carlo over noise seeds for the least-squares standard
errors; exact zero-order-hold samples of a mass with friction for the whole pipeline.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from nanostage import Stage
from nanostage.cli import main
from nanostage.compensators.config import ObserverConfig
from nanostage.friction import GMS, Coulomb, LuGre, Stribeck, response
from nanostage.identify import (
    FrictionEstimate,
    SmootherResult,
    acceleration_snr,
    default_cutoff,
    excitation_bandwidth,
    fit_gms,
    fit_lugre,
    fit_stribeck,
    identify,
    idim_ls,
    inverse_dynamics,
    zero_phase_derivatives,
)
from nanostage.io import Log

T = 1e-3
M, FV, FC, OFF = 12.0, 40.0, 3.0, -0.4


def kinematics(n=8000):
    """``x = sum a_i sin(w_i t)``, its velocity and acceleration in closed form."""
    t = np.arange(n) * T
    a = np.array([0.05, 0.02, 0.01])
    w = 2 * np.pi * np.array([0.4, 1.1, 2.3])
    x = (a * np.sin(np.outer(t, w))).sum(1)
    v = (a * w * np.cos(np.outer(t, w))).sum(1)
    acc = -(a * w**2 * np.sin(np.outer(t, w))).sum(1)
    return t, x, v, acc


def rigid_log(noise=0.0, seed=0, n=8000):
    t, x, v, a = kinematics(n)
    tau = M * a + FV * v + FC * np.sign(v) + OFF
    tau = tau + noise * np.random.default_rng(seed).standard_normal(n)
    return Log(time=t, position=x, force=tau)


def test_zero_phase_derivatives_match_the_closed_form():
    _, x, v, a = kinematics()
    _, dq, ddq = zero_phase_derivatives(x, T, 40.0)
    inner = slice(500, -500)  # away from the filter's edge transients
    # central differences: relative error (w T)^2 / 6 ~ 3.5e-5 at 2.3 Hz; achieved ~2e-5
    assert np.max(np.abs(dq - v)[inner]) < 1e-4 * np.abs(v).max()
    assert np.max(np.abs(ddq - a)[inner]) < 1e-4 * np.abs(a).max()


def test_excitation_bandwidth_and_cutoff_rule():
    t = np.arange(20_000) * T
    rng = np.random.default_rng(0)
    x = 0.01 * np.sin(2 * np.pi * 3.0 * t) + 1e-8 * rng.standard_normal(t.size)
    # Welch bins of 1000/4096 Hz: 3 Hz within one bin
    assert excitation_bandwidth(x, T) == pytest.approx(3.0, abs=0.25)
    # a 3 Hz motion in white noise: the acceleration stands above the floor only at
    # 3 Hz (SNR ~1e12) and the Hann window's leakage, falling as f^-6 in power, which
    # meets the floor about 10 Hz further up (achieved: 13.2 Hz)
    f, snr = acceleration_snr(x, T)
    assert snr[np.argmin(np.abs(f - 3.0))] > 1e6
    assert 3.0 < default_cutoff(x, T) < 20.0
    # white noise alone: the measured spectrum is the modelled floor (ratio ~1)
    assert np.median(snr[f > 50]) == pytest.approx(1.0, rel=0.1)
    # never above fs/4, whatever the motion (noise-free, or white acceleration, which the
    # differences cannot tell from noise)
    broad = np.cumsum(np.cumsum(rng.standard_normal(t.size))) * T**2
    for y in (0.01 * np.sin(2 * np.pi * 3.0 * t), broad):
        assert 0 < default_cutoff(y, T) <= 250.0


def test_idim_recovers_exact_parameters():
    res = idim_ls(rigid_log(), cutoff_hz=40.0)
    v = res.values
    # achieved: < 0.1 % (the only error is the filter smearing sign(dq) at the threshold)
    assert v["mass_kg"] == pytest.approx(M, rel=2e-3)
    assert v["viscous_n_s_per_m"] == pytest.approx(FV, rel=2e-3)
    assert v["coulomb_force_n"] == pytest.approx(FC, rel=5e-3)
    assert v["offset_n"] == pytest.approx(OFF, abs=5e-3)
    assert res.n_used < rigid_log().n_samples  # the slow samples are left out
    dec = idim_ls(rigid_log(), cutoff_hz=40.0, decimate=5)
    assert dec.values["mass_kg"] == pytest.approx(M, rel=5e-3)
    assert dec.n_used <= res.n_used // 5 + 1


def test_idim_standard_errors_match_a_monte_carlo():
    """White force noise: the spread of the estimates over seeds is the LS covariance."""
    est, se = [], []
    for seed in range(40):
        r = idim_ls(rigid_log(noise=0.5, seed=seed, n=3000), cutoff_hz=40.0)
        est.append([r.values[k] for k in ("mass_kg", "coulomb_force_n")])
        se.append([r.std_errors[k] for k in ("mass_kg", "coulomb_force_n")])
    spread = np.std(est, axis=0, ddof=1)
    # 40 seeds: the sample std is within ~25 % of the truth at 2 sigma
    assert np.allclose(spread, np.mean(se, axis=0), rtol=0.3)


# -- nonlinear fits on model-made data ------------------------------------------------
def fake_estimate(v, F, *, R=1e-16, mass=M):
    """A FrictionEstimate whose smoothed velocity and friction are the given arrays."""
    n = v.size
    t = np.arange(n) * T
    x = np.concatenate(([0.0], np.cumsum(v[:-1]) * T))
    states = np.column_stack([x, v, F, np.zeros(n)])
    std = np.tile([1e-9, 1e-7, 1e-3, 0.0], (n, 1))
    result = SmootherResult(states, states, std, std, np.zeros(n), np.ones(n))
    log = Log(time=t, position=x, force=F)
    cfg = ObserverConfig(Q=(0.0, 0.0, 1e-2, 0.0), R=R)
    return FrictionEstimate(log=log, mass=mass, force_constant=1.0, config=cfg, result=result)


def idim_start(est):
    """A neutral IDIM-like starting point: the only fields fit_stribeck reads."""
    return SimpleNamespace(
        values={"coulomb_force_n": 1.0, "viscous_n_s_per_m": 1.0, "offset_n": 0.0}
    )


def reversing_velocity(n=6000, vmax=2e-2):
    t = np.arange(n) * T
    return vmax * np.sin(2 * np.pi * 0.5 * t) * (1 + 0.3 * np.sin(2 * np.pi * 1.3 * t))


def test_stribeck_fit_returns_the_generating_parameters():
    true = Stribeck(
        coulomb_force=2.0,
        static_force=3.0,
        stribeck_velocity=2e-3,
        stribeck_exponent=1.5,
        viscous_coefficient=25.0,
    )
    v = reversing_velocity()
    est = fake_estimate(v, true.steady_state(v) + 0.3)
    fit = fit_stribeck(est, idim_start(est))
    got = fit.values
    # exact data: achieved ~1e-8
    assert got["coulomb_force_n"] == pytest.approx(2.0, rel=1e-5)
    assert got["static_force_n"] == pytest.approx(3.0, rel=1e-5)
    assert got["stribeck_velocity_m_s"] == pytest.approx(2e-3, rel=1e-5)
    assert got["stribeck_exponent"] == pytest.approx(1.5, rel=1e-5)
    assert got["viscous_n_s_per_m"] == pytest.approx(25.0, rel=1e-5)
    assert got["offset_n"] == pytest.approx(0.3, abs=1e-6)
    assert fit.rms_residual < 1e-6 and not fit.at_bound


def test_unidentifiable_stribeck_parameters_are_reported_not_invented():
    v = reversing_velocity()
    v = np.where(np.abs(v) < 5e-3, np.sign(v) * 5e-3, v)  # no slow sliding in the data
    est = fake_estimate(v, Coulomb(2.0, 25.0).steady_state(v))
    fit = fit_stribeck(est, idim_start(est))
    d = fit.to_dict()
    assert fit.values["coulomb_force_n"] == pytest.approx(2.0, rel=1e-4)
    assert "static_force_n" in fit.at_bound  # Fs = Fc: no Stribeck hump
    # with no hump, its velocity and exponent have no effect: no standard error
    assert {"stribeck_velocity_m_s", "stribeck_exponent"} <= set(d["unidentified"])
    assert d["parameters"]["stribeck_exponent"]["std_error"] is None


def test_lugre_fit_returns_the_generating_parameters():
    true = LuGre(
        bristle_stiffness=2e5,
        bristle_damping=150.0,
        viscous_coefficient=25.0,
        coulomb_force=2.0,
        static_force=2.5,
        stribeck_velocity=3e-3,
    )
    v = reversing_velocity(4000, vmax=5e-3)
    est = fake_estimate(v, response(true, v, T) - 0.2, R=(1e-7) ** 2)
    strib = fit_stribeck(est, idim_start(est))
    fit = fit_lugre(est, strib)
    got = fit.values
    # exact data (the model's own response): achieved ~1e-12 relative
    expected = {
        "bristle_stiffness_n_per_m": 2e5,
        "bristle_damping_n_s_per_m": 150.0,
        "coulomb_force_n": 2.0,
        "static_force_n": 2.5,
        "stribeck_velocity_m_s": 3e-3,
        "stribeck_exponent": 2.0,
        "viscous_n_s_per_m": 25.0,
    }
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=1e-6), key
    assert got["offset_n"] == pytest.approx(-0.2, abs=1e-6)
    assert fit.rms_residual < 1e-6 and not fit.at_bound
    assert isinstance(fit.friction, LuGre)


def test_gms_fit_returns_the_generating_presliding_distance():
    true = GMS.from_presliding(
        2.0, 2.4, 2e-5, n_elements=4, stribeck_velocity=3e-3, viscous_coefficient=25.0
    )
    v = reversing_velocity(4000, vmax=5e-3)
    est = fake_estimate(v, response(true, v, T) + 0.1, R=(1e-7) ** 2)
    strib = fit_stribeck(est, idim_start(est))
    fit = fit_gms(est, strib)
    got = fit.values
    expected = {
        "coulomb_force_n": 2.0,
        "static_force_n": 2.4,
        "presliding_distance_m": 2e-5,
        "stribeck_velocity_m_s": 3e-3,
        "stribeck_exponent": 2.0,
        "viscous_n_s_per_m": 25.0,
    }
    for key, value in expected.items():
        assert got[key] == pytest.approx(value, rel=1e-4), key
    assert got["offset_n"] == pytest.approx(0.1, abs=1e-5)
    assert fit.rms_residual < 1e-4


# -- cross-validation and the whole pipeline --------------------------------------------
def test_inverse_dynamics_of_the_true_model_predicts_the_force():
    log = rigid_log()
    good = inverse_dynamics(log, M, Coulomb(FC, FV), OFF, 40.0)
    bad = inverse_dynamics(log, 1.2 * M, Coulomb(FC, FV), OFF, 40.0)
    # achieved ~0.3 %: the filtered sign(dq) differs from sign(v) only at reversals
    assert good.relative_error < 0.01
    assert bad.rms_error > 5 * good.rms_error
    # the filter's edge transients (2 cutoff periods = 50 samples each end) are left out
    assert good.to_dict()["n_samples"] == log.n_samples - 100


def zoh_log(n=5000, seed=0, q=1e-7):
    """A 2 kg mass pushed by a sine through Coulomb-like friction and an offset."""
    m = 2.0
    t = np.arange(n) * T
    force = 6.0 * np.sin(2 * np.pi * 1.0 * t) + 0.6 * np.sin(2 * np.pi * 3.1 * t)
    s = np.zeros(2)
    x = np.empty(n)
    for k in range(n):
        x[k] = s[0]
        fr = 1.0 * np.tanh(s[1] / 1e-4) + 3.0 * s[1] - 0.25  # -0.25 N: an offset
        # exact ZOH of m dv/dt = u - F with u - F held over the period
        f = force[k] - fr
        s = np.array([s[0] + T * s[1] + T**2 / (2 * m) * f, s[1] + T / m * f])
    x = q * np.round(x / q)
    return Log(time=t, position=x, force=force), m


def test_identify_pipeline_and_stage_round_trip(tmp_path):
    log, m = zoh_log()
    a, b = log.split(0.5)
    ident = identify(a, models=("coulomb-viscous", "stribeck"), validation_log=b)
    v = ident.idim.values
    assert v["mass_kg"] == pytest.approx(m, rel=0.02)
    assert v["coulomb_force_n"] == pytest.approx(1.0, rel=0.05)
    assert v["viscous_n_s_per_m"] == pytest.approx(3.0, rel=0.05)
    assert v["offset_n"] == pytest.approx(-0.25, abs=0.05)
    d = json.loads(ident.to_json())
    p = d["models"]["coulomb-viscous"]["parameters"]
    assert {"mass_kg", "coulomb_force_n", "viscous_n_s_per_m", "offset_n"} <= set(p)
    assert all(math.isfinite(e["std_error"]) for e in p.values())
    assert d["models"]["stribeck"]["parameters"]["mass_kg"]["from"] == "IDIM-LS"
    assert set(d["validation"]) == {"coulomb-viscous", "stribeck"}
    assert d["validation"]["coulomb-viscous"]["relative_error"] < 0.1
    stage = ident.stage("stribeck")
    assert stage.mass == pytest.approx(v["mass_kg"]) and stage.force_constant == 1.0
    assert stage.offset_current == pytest.approx(-ident.fits["stribeck"].offset)
    assert stage.control_rate == pytest.approx(1 / T)
    path = tmp_path / "stage.toml"
    stage.to_toml(path)
    assert Stage.from_toml(path) == stage


def write_csv(path, log):
    cols = np.column_stack([log.time, log.position, log.force / 35.15])
    np.savetxt(path, cols, delimiter=",", header="t,qm,vir", comments="", fmt="%.12g")
    return path


def test_cli_identify_writes_json_stage_and_report_and_simulate_reads_the_stage(tmp_path):
    log, _ = zoh_log(n=4000)
    a, b = log.split(0.5)
    pa, pb = write_csv(tmp_path / "a.csv", a), write_csv(tmp_path / "b.csv", b)
    out = tmp_path / "id"
    argv = [
        "identify",
        str(pa),
        "--position-column",
        "qm",
        "--force-column",
        "vir",
        "--force-scale",
        "35.15",
        "--validate",
        str(pb),
        "--model",
        "lugre",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    d = json.loads((out / "identification.json").read_text())
    assert set(d["models"]) == {"coulomb-viscous", "stribeck", "lugre", "gms"}
    for entry in d["models"].values():
        assert "rms_residual_n" in entry and "mass_kg" in entry["parameters"]
    report = (out / "report.html").read_text()
    assert 'id="model-lugre"' in report and 'id="validation"' in report
    assert (
        report.count("<img") == 7
    )  # idim, stribeck, presliding, friction_time, lugre, gms, validation
    for name in ("stage.toml", "observer.toml", "idim.png", "stribeck.png", "validation.png"):
        assert (out / name).stat().st_size > 0, name
    assert isinstance(Stage.from_toml(out / "stage.toml").friction, LuGre)
    sim = tmp_path / "sim"
    assert (
        main(
            [
                "simulate",
                "--stage",
                str(out / "stage.toml"),
                "--duration-s",
                "0.5",
                "--out",
                str(sim),
            ]
        )
        == 0
    )
    assert (sim / "summary.json").is_file()


def _run(*args):
    return subprocess.run(
        [sys.executable, "-m", "nanostage.cli", *args], capture_output=True, text=True
    )


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--cutoff-hz", "600"], "--cutoff-hz must be below"),
        (["--validate-split", "1"], "argument --validate-split: must be a number in (0, 1)"),
        (["--model", "dahl"], "--model"),
        (["--decimate", "0"], "--decimate"),
        (["--force-scale", "gtau"], "force_scale (--force-scale) 'gtau' is neither"),
    ],
)
def test_cli_identify_bad_input_exits_2_and_writes_nothing(tmp_path, extra, needle):
    log, _ = zoh_log(n=600)
    path = write_csv(tmp_path / "a.csv", log)
    out = tmp_path / "never"
    proc = _run(
        "identify",
        str(path),
        "--position-column",
        "qm",
        "--force-column",
        "vir",
        "--out",
        str(out),
        *extra,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and needle in proc.stderr, proc.stderr
    assert not out.exists()
