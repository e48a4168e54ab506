"""Validation on a real system: the EMPS benchmark (../shared/data/emps, see its README).

Reference: A. Janot, M. Gautier, M. Brunot, "Data set and reference models of EMPS",
Nonlinear System Identification Benchmarks workshop, 2019; published IDIM-LS values
M = 95.1089 kg, Fv = 203.5034 N s/m, Fc = 20.3935 N, offset = -3.1648 N. nanostage must
recover them within 5 % (0.5 N for the offset), with its own documented filter rule; the
published numbers are the check, not an input. Skipped with the reason when the data are
absent (``NANOSTAGE_DATA`` points elsewhere).
"""

from __future__ import annotations

import numpy as np
import pytest

from nanostage.identify import estimate, identify, idim_ls, zero_phase_derivatives
from nanostage.io import load_log

PUBLISHED = {
    "mass_kg": 95.1089,
    "viscous_n_s_per_m": 203.5034,
    "coulomb_force_n": 20.3935,
    "offset_n": -3.1648,
}


@pytest.fixture(scope="module")
def emps(data_dir):
    path = data_dir / "emps" / "DATA_EMPS.mat"
    if not path.is_file():
        pytest.skip(f"EMPS data not found at {path}")
    return load_log(
        path, position_column="qm", force_column="vir", reference_column="qg", force_scale="gtau"
    )


def within_published(values):
    for key in ("mass_kg", "viscous_n_s_per_m", "coulomb_force_n"):
        assert values[key] == pytest.approx(PUBLISHED[key], rel=0.05), key
    assert values["offset_n"] == pytest.approx(PUBLISHED["offset_n"], abs=0.5)


def test_idim_recovers_the_published_parameters(emps):
    res = idim_ls(emps)
    # achieved (cutoff 72.3 Hz by the noise-floor rule): M +0.02 %, Fv +0.14 %,
    # Fc -0.13 %, offset -0.029 N (-0.9 %)
    within_published(res.values)
    assert 20.0 < res.cutoff_hz < 250.0  # far above the ~4 Hz excitation, below fs/4
    assert all(res.std_errors[k] < 0.01 * abs(v) for k, v in res.values.items())


def test_observer_friction_agrees_with_the_reference_model_at_constant_velocity(emps):
    idim = idim_ls(emps)
    est = estimate(emps, idim.mass)
    _, dq, _ = zero_phase_derivatives(emps.position, emps.period, idim.cutoff_hz)
    p = PUBLISHED
    reference = p["viscous_n_s_per_m"] * dq + p["coulomb_force_n"] * np.sign(dq) + p["offset_n"]
    cv = est.constant_velocity()
    assert cv.sum() > 0.5 * emps.n_samples  # EMPS is mostly constant-velocity travel
    observer = est.friction_filtered[cv]
    corr = np.corrcoef(observer, reference[cv])[0, 1]
    rms = np.sqrt(np.mean((observer - reference[cv]) ** 2))
    measured = np.sqrt(np.mean((emps.force[cv] - reference[cv]) ** 2))
    # achieved: correlation 0.9989, RMS difference 1.94 N (smoother 1.86 N), against
    # 2.27 N for the measured force itself in the same phases
    assert corr > 0.99
    assert rms < measured


def test_halves_identify_alike_and_cross_validate(emps):
    first, second = emps.split(0.5)
    ident = identify(first, models=("coulomb-viscous", "stribeck"), validation_log=second)
    within_published(ident.idim.values)
    within_published(idim_ls(second).values)
    val = ident.validations["coulomb-viscous"]
    # achieved: RMS error 2.44 N on the second half (relative error 4.5 %), against an RMS
    # residual of 2.22 N on the first: the model carries over to unseen data
    assert val.rms_error < 1.5 * ident.idim.rms_residual
    assert val.relative_error < 0.1
