"""Stage: validation at the boundary, TOML round trip, refusal of unknown keys and bad types."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nanostage import FlexibleMode, Stage
from nanostage.friction import GMS, LuGre, Stribeck

FLEX = {"mode": FlexibleMode(250.0, damping=0.05, mass_ratio=0.3), "command_delay": 2}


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
    # a rigid stage, no command delay, ideal commutation, an empty mode table
    assert p[st.HAS_MODE] == 0 and p[st.CMD_DELAY] == 0 and p[st.HALL_PITCH] == 0
    assert not p[st.ZOH :].any()


def test_new_fields_default_to_todays_plant():
    # issue 10: the defaults keep the rigid, undelayed, ideally commutated plant
    s = Stage.default()
    assert s.mode is None and s.command_delay == 0 and s.hall_pitch == 0.0


def test_pack_holds_the_mode_and_delays():
    from nanostage import stage as st

    s = Stage.default().replace(hall_pitch=0.03, **FLEX)
    p = s.pack()
    assert p.shape == (st.N_PACKED,)
    assert p[st.HAS_MODE] == 1 and p[st.CMD_DELAY] == 2 and p[st.HALL_PITCH] == 0.03
    free, clamped = s.mode.zoh(s.mass, 1 / (s.sensor_rate * s.substeps))
    np.testing.assert_array_equal(p[st.ZOH : st.ZOH_CLAMPED], free.ravel())
    np.testing.assert_array_equal(p[st.ZOH_CLAMPED : st.N_PACKED], clamped.ravel())


def test_mode_derived_quantities_are_the_two_body_closed_forms():
    # w^2 = k (m1 + m2) / (m1 m2) and c = 2 zeta w mu (issue 10's definition)
    mode = FlexibleMode(200.0, damping=0.03, mass_ratio=0.25)
    m1, m2 = mode.masses(8.0)
    assert (m1, m2) == (6.0, 2.0)
    w = 2 * math.pi * 200.0
    assert mode.stiffness(8.0) == pytest.approx(w**2 * m1 * m2 / (m1 + m2), rel=1e-14)
    k = mode.stiffness(8.0)
    assert math.sqrt(k * (m1 + m2) / (m1 * m2)) == pytest.approx(w, rel=1e-14)
    assert mode.damper(8.0) == pytest.approx(2 * 0.03 * w * m1 * m2 / 8.0, rel=1e-14)


@pytest.mark.parametrize(
    "friction",
    [
        None,
        LuGre(1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3),
        Stribeck(0.2, 0.25, 1e-4, viscous_coefficient=1.0),
        "flexible",
    ],
)
def test_toml_round_trip(tmp_path, friction):
    if friction == "flexible":
        stage = Stage.default().replace(hall_pitch=0.032, **FLEX)
    elif friction is None:
        stage = Stage.default()
    else:
        stage = Stage.default().replace(friction=friction)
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


def test_mode_table_takes_its_own_defaults(tmp_path):
    # a [mode] table needs only its frequency; no table at all is a rigid slider
    path = tmp_path / "s.toml"
    path.write_text("[mode]\nfrequency = 180.0\n")
    assert Stage.from_toml(path).mode == FlexibleMode(180.0)
    assert "[mode]" not in Stage.default().to_toml()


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
        ("[mode]\ndamping = 0.1\n", r"mode: missing key\(s\) frequency"),
        ("[mode]\nfrequency = 100.0\nq = 3\n", r"mode: unknown key\(s\) q"),
        ("[mode]\nfrequency = -100.0\n", r"mode: frequency must be in \(0, 1e\+06\] Hz"),
        ("[mode]\nfrequency = 1e2\ndamping = 1.0\n", r"mode: damping must be in \[0, 1\)"),
        ("mode = 250.0\n", r"mode must be a table, got float"),
        ("command_delay = 101\n", r"command_delay must be an integer in \[0, 100\]"),
        ("hall_pitch = -0.01\n", r"hall_pitch must be in \[0, 10\] m, got -0.01"),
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
        ("mode", 250.0, "mode must be a nanostage.FlexibleMode or None, got float"),
        ("command_delay", -1, r"command_delay must be an integer in \[0, 100\], got -1"),
        ("command_delay", 0.5, "command_delay must be an integer, got 0.5"),
        ("hall_pitch", math.inf, "hall_pitch must be a finite number m"),
    ],
)
def test_bad_fields_name_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        Stage.default().replace(**{field: value})


def test_replace_refuses_unknown_fields():
    with pytest.raises(ValueError, match="unknown Stage field"):
        Stage.default().replace(weight=3.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"frequency": 0.0}, r"frequency must be in \(0, 1e\+06\] Hz, got 0.0"),
        ({"frequency": 100.0, "damping": -0.1}, r"damping must be in \[0, 1\), got -0.1"),
        ({"frequency": 100.0, "mass_ratio": 1.0}, r"mass_ratio must be in \(0, 1\), got 1.0"),
        ({"frequency": 100.0, "mass_ratio": 0}, r"mass_ratio must be in \(0, 1\), got 0"),
        ({"frequency": "fast"}, "frequency must be a finite number Hz, got 'fast'"),
    ],
)
def test_bad_mode_fields_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message):
        FlexibleMode(**kwargs)
