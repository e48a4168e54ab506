"""A string is never a number: wrong TOML types are refused at the boundary, naming the key
(issue: `coulomb_force = "0.2"` used to reach numba and fail with a 46-line TypingError)."""

from __future__ import annotations

import numpy as np
import pytest

from nanostage import Stage
from nanostage.compensators import ObserverConfig, VelocityScaledR
from nanostage.friction import Coulomb, LuGre

STAGE_HEAD = "mass = 10.0\nforce_constant = 10.0\n[friction]\n"


@pytest.mark.parametrize(
    ("friction", "message"),
    [
        ('model = "Coulomb"\ncoulomb_force = "0.2"\n', r"coulomb_force must be a finite number"),
        (
            'model = "LuGre"\nbristle_stiffness = "1e5"\nbristle_damping = 300.0\n'
            "viscous_coefficient = 2.0\ncoulomb_force = 0.2\nstatic_force = 0.25\n"
            "stribeck_velocity = 1e-4\n",
            r"bristle_stiffness must be a finite number",
        ),
        ("model = [1, 2]\n", r"model must be one of"),
        ("model = {a = 1}\n", r"model must be one of"),
        ('model = "Coulomb"\ncoulomb_force = true\n', r"coulomb_force must be a finite number"),
    ],
)
def test_friction_of_a_wrong_type_is_refused(tmp_path, friction, message):
    path = tmp_path / "stage.toml"
    path.write_text(STAGE_HEAD + friction)
    with pytest.raises(ValueError, match=message) as info:
        Stage.from_toml(path)
    assert str(path) in str(info.value)


def test_stage_number_as_a_string_is_refused(tmp_path):
    path = tmp_path / "stage.toml"
    path.write_text('mass = "10"\nforce_constant = 10.0\n')
    with pytest.raises(ValueError, match=r"mass must be a finite number kg, got '10'"):
        Stage.from_toml(path)


def test_observer_q_as_a_string_is_not_read_digit_by_digit(tmp_path):
    path = tmp_path / "observer.toml"
    path.write_text('[observer]\nQ = "1234"\nR = 1e9\n')
    with pytest.raises(ValueError, match=r"Q must be a list of 4 non-negative variances"):
        ObserverConfig.from_toml(path)


def test_schedule_exponent_as_a_string_is_refused(tmp_path):
    path = tmp_path / "observer.toml"
    path.write_text(
        "[observer]\nQ = [1e-16, 100.0, 1e17, 100.0]\nR = 1e9\n[observer.r_schedule]\n"
        'kind = "velocity-scaled"\nreference_velocity = 2e-5\nexponent = "2"\n'
    )
    with pytest.raises(ValueError, match=r"exponent must be a finite number"):
        ObserverConfig.from_toml(path)


@pytest.mark.parametrize(
    "model",
    [
        Coulomb(np.float32(0.2), 1),
        LuGre(np.int64(100000), 300, 2, np.float32(0.2), 0.25, 1e-4),
    ],
)
def test_models_store_the_converted_floats(model):
    # numpy scalars and ints are numbers; the model keeps plain floats, not the input
    for name in ("coulomb_force", "viscous_coefficient"):
        assert type(getattr(model, name)) is float


def test_vectorised_inputs_are_not_numbers():
    with pytest.raises(ValueError, match="coulomb_force must be a finite number"):
        Coulomb(np.array([0.2]))
    with pytest.raises(ValueError, match="reference_velocity must be a finite number"):
        VelocityScaledR(reference_velocity="2e-5")
