"""Warnings when identified or estimated values look like a unit error (the run succeeds).

On the real EMPS log (../shared/data/emps, README): ``vir`` is the drive command in volts
and ``tau = gtau * vir`` with gtau = 35.15 N/V; left unscaled, IDIM-LS gives M = 2.71 kg
(95.13 / 35.15), a fit as good as the scaled one, so only the warnings tell.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

from nanostage.cli import main
from nanostage.identify import estimate, idim_ls
from nanostage.identify.plausibility import friction_against_weight, inertia_against_drive
from nanostage.io import Log


def run(argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(argv)
    return rc, err.getvalue()


@pytest.fixture(scope="module")
def emps_path(data_dir):
    path = data_dir / "emps" / "DATA_EMPS.mat"
    if not path.is_file():
        pytest.skip(f"EMPS data not found at {path}")
    return path


EMPS = ["--position-column", "qm", "--force-column", "vir"]


def _messages(err: str) -> str:
    """The program's messages in ``err``, without the command's progress lines."""
    return "".join(x for x in err.splitlines(keepends=True) if x.startswith("nanostage: "))


def test_emps_identify_without_the_drive_gain_warns_in_one_line(emps_path, tmp_path):
    rc, err = run(["identify", str(emps_path), *EMPS, "--out", str(tmp_path / "a")])
    err = _messages(err)  # without identify's progress lines
    assert rc == 0 and err.count("\n") == 1, err
    assert err.startswith("nanostage: warning: DATA_EMPS.mat: the force column 'vir'")
    assert "--force-scale" in err and "gtau = 35.15" in err
    rc, err = run(["identify", str(emps_path), *EMPS, "--force-scale", "gtau",
                   "--out", str(tmp_path / "b")])  # fmt: skip
    assert rc == 0 and _messages(err) == ""


def test_emps_estimate_with_the_published_mass_but_no_gain_warns(emps_path, tmp_path):
    # M = 95.1 kg (docs/validation.md) on forces in volts: M a reaches 115 N against the
    # largest "force" of 4.33 (V), 26 times it
    argv = ["estimate", str(emps_path), *EMPS, "--mass", "95.127"]
    rc, err = run([*argv, "--out", str(tmp_path / "a")])
    assert rc == 0 and err.count("\n") == 1, err
    assert "the inertial force M a reaches" in err and "cannot accelerate it" in err
    rc, err = run([*argv, "--force-scale", "35.15", "--out", str(tmp_path / "b")])
    assert rc == 0 and err == ""
    # --force-scale 1 says the column is in newtons: only the physics check remains
    rc, err = run([*argv, "--force-scale", "1", "--out", str(tmp_path / "c")])
    assert rc == 0 and "stays within" not in err and "inertial force" in err


def sine_log(position_scale=1.0):
    """2 kg, Fc = 0.5 N, Fv = 0.3 N s/m on a 10 mm, 1 Hz sine (closed-form a and v)."""
    t = np.arange(4000) * 1e-3
    w = 2 * np.pi
    x, v, a = 0.01 * np.sin(w * t), 0.01 * w * np.cos(w * t), -0.01 * w**2 * np.sin(w * t)
    force = 2.0 * a + 0.5 * np.sign(v) + 0.3 * v
    return Log(time=t, position=x * position_scale, force=force)


def test_friction_many_times_the_weight_means_a_position_unit_error():
    assert friction_against_weight(idim_ls(sine_log())) is None  # 0.5 N vs 19.6 N
    # the same log in mm read as m: M 1000 times too small, Fc unchanged: 25 M g
    found = friction_against_weight(idim_ls(sine_log(1e3)))
    assert found is not None and "--position-unit" in found


def test_inertia_far_above_the_drive_means_a_mass_or_force_error():
    log = sine_log()
    assert inertia_against_drive(estimate(log, 2.0)) is None
    # 100 kg on the same motion: M a = 3.9 kN against 0.9 N of drive
    found = inertia_against_drive(estimate(log, 100.0))
    assert found is not None and "--mass" in found
