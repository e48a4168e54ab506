"""Stage: validation at the boundary, TOML round trip, refusal of unknown keys and bad types."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanostage import Stage
from nanostage.friction import GMS, LuGre, Stribeck


def test_default_stage_is_the_documented_one():
    stage = Stage.default()
    assert isinstance(stage.friction, GMS)
    # founding paper: 16-bit DAC, 0.1 nm interferometer at 25 kHz, controller at 6.25 kHz
    assert stage.dac_bits == 16
    assert stage.sensor_resolution == pytest.approx(0.1e-9)
    assert stage.sensor_rate == 25_000.0 and stage.control_rate == 6_250.0
    assert stage.samples_per_control == 4
    assert stage.current_lsb == pytest.approx(2 * stage.current_limit / 2**16)


def test_pack_layout_matches_the_index_constants():
    from nanostage import stage as st

    s = Stage.default()
    p = s.pack()
    assert p.shape == (st.N_PACKED,)
    assert p[st.MASS] == s.mass and p[st.KA] == s.force_constant
    assert p[st.SENSOR_DT] == 1 / s.sensor_rate and p[st.RATIO] == 4
    assert p[st.I_LSB] == s.current_lsb and p[st.DELAY] == s.measurement_delay


@pytest.mark.parametrize(
    "friction",
    [
        None,
        LuGre(1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3),
        Stribeck(0.2, 0.25, 1e-4, viscous_coefficient=1.0),
    ],
)
def test_toml_round_trip(tmp_path, friction):
    stage = Stage.default() if friction is None else Stage.default().replace(friction=friction)
    path = tmp_path / "stage.toml"
    text = stage.to_toml(path)
    assert path.read_text() == text
    back = Stage.from_toml(path)
    assert back == stage
    np.testing.assert_array_equal(back.pack(), stage.pack())
    np.testing.assert_array_equal(back.friction.pack(), stage.friction.pack())


def test_partial_toml_takes_the_defaults(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("mass = 4.5\n")
    stage = Stage.from_toml(path)
    assert stage.mass == 4.5
    assert stage.replace(mass=Stage.default().mass) == Stage.default()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("mas = 4.5\n", r"unknown key\(s\) mas"),
        ('mass = "heavy"\n', r"mass must be a finite number kg, got 'heavy'"),
        ("mass = -1.0\n", r"mass must be in \[1e-06, 1e\+06\] kg, got -1.0"),
        ("dac_bits = 40\n", r"dac_bits must be an integer in \[0, 32\]"),
        ("control_rate = 7000.0\n", r"control_rate must divide sensor_rate"),
        ("mass = true\n", r"mass must be a finite number"),
        ('[friction]\nmodel = "Magic"\n', r"model must be one of"),
        ('[friction]\nmodel = "Coulomb"\ncoulomb_force = 1.0\nfoo = 2\n', r"unknown key\(s\) foo"),
        ('[friction]\nmodel = "LuGre"\n', r"missing key\(s\) bristle_stiffness"),
        ("mass = \n", r"not valid TOML"),
    ],
)
def test_bad_toml_is_refused_with_a_clear_message(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as info:
        Stage.from_toml(path)
    assert str(path) in str(info.value)


def test_missing_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        Stage.from_toml(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mass", 0.0, r"mass must be in \[1e-06, 1e\+06\] kg"),
        ("force_constant", math.nan, "force_constant must be a finite number"),
        ("current_limit", -2.0, r"current_limit must be in \(0, 10000\] A"),
        ("sensor_noise", -1e-9, r"sensor_noise must be in \[0, 0.001\]"),
        ("measurement_delay", 1.5, "measurement_delay must be an integer"),
        ("substeps", 0, r"substeps must be an integer in \[1, 1000\]"),
        ("offset_current", 3.0, r"offset_current must be in \(-2, 2\)"),
        ("ripple_period", 0.0, "ripple_period must be > 0"),
        ("friction", "GMS", "friction must be a nanostage.friction model"),
    ],
)
def test_bad_fields_name_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        Stage.default().replace(**{field: value})


def test_replace_refuses_unknown_fields():
    with pytest.raises(ValueError, match="unknown Stage field"):
        Stage.default().replace(weight=3.0)
