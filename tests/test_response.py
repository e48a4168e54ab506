"""`response` and `mass_response`: input validation and the time/sign conventions.

Conventions under test (docstrings of nanostage.friction.response):

* ``response``: ``velocity[k]`` is held over step ``k``; ``F[k]`` is the friction at the
  end of that step, time ``(k + 1) dt``; every call starts from rest.
* ``mass_response``: ``m dv/dt = u - F`` with ``u = force + stiffness (anchor - x)`` held
  over each step, semi-implicit Euler (``v`` first, then ``x``); ``MassResponse.t[k] =
  (k + 1) dt``; ``applied_force[k]`` uses the position at the start of step ``k``.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from nanostage.friction import Coulomb, LuGre, MassResponse, Stribeck, mass_response, response

LUGRE = LuGre(1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3)  # Canudas de Wit 1995, Table I
MODELS = [LUGRE, Stribeck(1.0, 1.5, 1e-3), Coulomb(coulomb_force=1.0, viscous_coefficient=0.4)]
MODEL_IDS = ["lugre", "stribeck", "coulomb"]
GOOD_V = np.array([0.0, 1e-3, -2e-3])
GOOD_F = np.array([0.5, 2.0, 2.0, -3.0])


# ------------------------------------------------------------------------ validation


@pytest.mark.parametrize(
    "bad",
    [None, object(), {"coulomb_force": 1.0}, LuGre, "lugre"],
    ids=["None", "object", "dict", "class", "str"],
)
def test_response_refuses_a_non_model(bad):
    with pytest.raises(ValueError, match=r"^model must be a nanostage\.friction model"):
        response(bad, GOOD_V, 1e-4)
    with pytest.raises(ValueError, match=r"^model must be a nanostage\.friction model"):
        mass_response(bad, 1.0, 1e-4, GOOD_F)


BAD_ARRAYS = [
    (np.zeros((2, 3)), r"must be a 1-D array, got an array of shape \(2, 3\)"),
    pytest.param(np.float64(1e-3), r"must be a 1-D array, got an array of shape \(\)", id="0-D"),
    (np.array([]), r"must hold at least 1 sample\(s\), got 0"),
    (
        np.array([0.0, np.nan, 1.0]),
        r"must hold only finite values, got nan at index 1",
    ),
    (np.array([np.inf]), r"must hold only finite values, got inf at index 0"),
    (["a", "b"], r"must be a 1-D array of numbers"),
]


@pytest.mark.parametrize(("bad", "message"), BAD_ARRAYS, ids=lambda x: str(x)[:20])
def test_response_refuses_a_bad_velocity(bad, message):
    with pytest.raises(ValueError, match=r"^velocity " + message):
        response(LUGRE, bad, 1e-4)


@pytest.mark.parametrize(("bad", "message"), BAD_ARRAYS, ids=lambda x: str(x)[:20])
def test_mass_response_refuses_a_bad_force(bad, message):
    with pytest.raises(ValueError, match=r"^force " + message):
        mass_response(LUGRE, 1.0, 1e-4, bad)


@pytest.mark.parametrize(("bad", "message"), BAD_ARRAYS, ids=lambda x: str(x)[:20])
def test_mass_response_refuses_a_bad_anchor(bad, message):
    with pytest.raises(ValueError, match=r"^anchor " + message):
        mass_response(LUGRE, 1.0, 1e-4, GOOD_F, stiffness=1.0, anchor=bad)


@pytest.mark.parametrize(
    ("dt", "message"),
    [
        (0.0, r"^dt must be > 0 s, got 0\.0$"),
        (-1e-3, r"^dt must be > 0 s, got -0\.001$"),
        (math.nan, r"^dt must be a finite number s, got nan$"),
        (math.inf, r"^dt must be a finite number s, got inf$"),
        ("1e-3x", r"^dt must be a finite number s, got '1e-3x'$"),
        (True, r"^dt must be a finite number s, got True$"),
        (None, r"^dt must be a finite number s, got None$"),
    ],
)
def test_a_bad_step_is_refused_quoting_the_value(dt, message):
    with pytest.raises(ValueError, match=message):
        response(LUGRE, GOOD_V, dt)
    with pytest.raises(ValueError, match=message):
        mass_response(LUGRE, 1.0, dt, GOOD_F)


@pytest.mark.parametrize(
    ("mass", "message"),
    [
        (-1.0, r"^mass must be > 0 kg, got -1\.0$"),
        (0.0, r"^mass must be > 0 kg, got 0\.0$"),
        (math.nan, r"^mass must be a finite number kg, got nan$"),
        ([1.0], r"^mass must be a finite number kg, got \[1\.0\]$"),
    ],
)
def test_mass_response_refuses_a_bad_mass(mass, message):
    with pytest.raises(ValueError, match=message):
        mass_response(LUGRE, mass, 1e-4, GOOD_F)


@pytest.mark.parametrize(
    ("stiffness", "message"),
    [
        (-2.0, r"^stiffness must be >= 0 N/m, got -2\.0$"),
        (math.inf, r"^stiffness must be a finite number N/m, got inf$"),
    ],
)
def test_mass_response_refuses_a_bad_stiffness(stiffness, message):
    with pytest.raises(ValueError, match=message):
        mass_response(LUGRE, 1.0, 1e-4, GOOD_F, stiffness=stiffness)


@pytest.mark.parametrize("length", [1, 3, 5])
def test_mass_response_refuses_an_anchor_of_another_length(length):
    with pytest.raises(
        ValueError, match=rf"^anchor must have the length of force \(4\), got {length}$"
    ):
        mass_response(LUGRE, 1.0, 1e-4, GOOD_F, stiffness=1.0, anchor=np.zeros(length))


# ----------------------------------------------------------------------- conventions


@pytest.mark.kernel
def test_response_output_k_is_the_force_at_the_end_of_step_k():
    # LuGre at held v from z = 0, eq. (1) solved in closed form:
    # z(t) = z_ss (1 - exp(-a t)), a = sigma0 |v| / g(v), z_ss = g(v) / sigma0 (v > 0).
    # F[k] must be eq. (3) at t = (k + 1) dt, not at k dt.
    v, dt = 2e-3, 1e-4
    sigma0, sigma1, sigma2, Fc, Fs, vs, _ = LUGRE.pack()
    g = Fc + (Fs - Fc) * math.exp(-((v / vs) ** 2))
    a = sigma0 * v / g
    t = dt * np.arange(1, 6)
    z = g / sigma0 * -np.expm1(-a * t)
    expected = sigma0 * z + sigma1 * (v - a * z) + sigma2 * v
    np.testing.assert_allclose(response(LUGRE, np.full(5, v), dt), expected, rtol=1e-13)


@pytest.mark.kernel
@pytest.mark.parametrize("model", MODELS, ids=MODEL_IDS)
def test_response_is_causal_and_starts_from_rest(model):
    # velocity[k] acts on step k only: changing sample 5 changes F[5] and later outputs,
    # never the earlier ones; every call starts with the model's zero state.
    rng = np.random.default_rng(3)
    v = rng.uniform(-3e-3, 3e-3, 12)
    F = response(model, v, 1e-4)
    w = v.copy()
    w[5] += 1e-3
    G = response(model, w, 1e-4)
    np.testing.assert_array_equal(G[:5], F[:5])
    assert G[5] != F[5]
    np.testing.assert_array_equal(response(model, v, 1e-4), F)  # no state left behind
    # the input is not modified, and any 1-D array-like works (strided view, list)
    np.testing.assert_array_equal(v, w - np.eye(12)[5] * 1e-3)
    long = np.repeat(v, 2)
    np.testing.assert_array_equal(response(model, long[::2], 1e-4), F)
    np.testing.assert_array_equal(response(model, list(v), 1e-4), F)
    assert F.dtype == np.float64 and F.shape == v.shape


@pytest.mark.kernel
@pytest.mark.parametrize("model", MODELS, ids=MODEL_IDS)
def test_steady_sliding_friction_has_the_sign_of_the_velocity(model):
    # sign convention of FrictionModel: F opposes motion, so in steady sliding F ~ sgn(v)
    v = np.array([0.05] * 50 + [-0.05] * 50)
    F = response(model, v, 1e-3)
    assert F[49] > 0.0 and F[-1] < 0.0
    np.testing.assert_allclose(F[[49, -1]], model.steady_state(v[[49, -1]]), rtol=1e-9)


@pytest.mark.kernel
@pytest.mark.parametrize("model", MODELS, ids=MODEL_IDS)
def test_mass_response_time_base_and_plant_equation(model):
    # m (v_k - v_{k-1}) = dt (u_k - F_k) and x_k - x_{k-1} = dt v_k (semi-implicit Euler),
    # from rest (x_{-1} = v_{-1} = 0); u_k = force_k + stiffness (anchor_k - x_{k-1}).
    dt, mass, stiffness = 1e-3, 0.8, 3.0
    n = 400
    force = 2.5 * np.sin(np.linspace(0.0, 6.0, n))
    anchor = 0.05 * np.cos(np.linspace(0.0, 4.0, n))
    r = mass_response(model, mass, dt, force, stiffness=stiffness, anchor=anchor)
    assert isinstance(r, MassResponse)
    for name in ("t", "position", "velocity", "friction", "applied_force"):
        assert getattr(r, name).shape == (n,), name
    np.testing.assert_allclose(r.t, dt * np.arange(1, n + 1), rtol=1e-15)
    x_start = np.concatenate(([0.0], r.position[:-1]))
    v_start = np.concatenate(([0.0], r.velocity[:-1]))
    np.testing.assert_allclose(
        r.applied_force, force + stiffness * (anchor - x_start), rtol=1e-14, atol=1e-14
    )
    scale = np.abs(r.applied_force).max()
    np.testing.assert_allclose(
        mass * (r.velocity - v_start),
        dt * (r.applied_force - r.friction),
        rtol=0.0,
        atol=1e-12 * scale * dt,
    )
    # (differences of x lose the digits of |x|: compare at that scale)
    np.testing.assert_allclose(
        r.position - x_start, dt * r.velocity, rtol=0.0, atol=1e-15 * np.abs(r.position).max()
    )
    # the friction is the model's step at the velocity held over the step: for the static
    # models outside the stick band that is the steady state at the start-of-step velocity
    if model.n_states == 0:
        sliding = np.abs(v_start) > 1e-3
        slide_idx = np.flatnonzero(sliding & (np.sign(r.velocity) == np.sign(v_start)))
        assert slide_idx.size > 50
        np.testing.assert_allclose(
            r.friction[slide_idx], model.steady_state(v_start[slide_idx]), rtol=1e-14
        )


@pytest.mark.kernel
def test_mass_response_without_anchor_is_the_spring_to_the_origin():
    # anchor omitted = zeros; stiffness 0 (default) ignores the anchor altogether
    force = np.full(300, 2.0)
    a = mass_response(LUGRE, 1.0, 1e-3, force, stiffness=5.0)
    b = mass_response(LUGRE, 1.0, 1e-3, force, stiffness=5.0, anchor=np.zeros(300))
    np.testing.assert_array_equal(a.position, b.position)
    c = mass_response(LUGRE, 1.0, 1e-3, force)
    d = mass_response(LUGRE, 1.0, 1e-3, force, anchor=np.linspace(0.0, 1.0, 300))
    np.testing.assert_array_equal(c.position, d.position)
    np.testing.assert_array_equal(c.applied_force, force)
    # inputs untouched, repeated calls identical (each starts from rest)
    np.testing.assert_array_equal(force, 2.0)
    np.testing.assert_array_equal(mass_response(LUGRE, 1.0, 1e-3, list(force)).position, c.position)


def test_mass_response_plot_draws_the_three_panels():
    r = mass_response(Coulomb(coulomb_force=1.0), 1.0, 1e-3, np.linspace(0.0, 2.0, 200))
    fig = r.plot()
    try:
        axes = fig.axes
        assert len(axes) == 3
        assert [ax.get_ylabel() for ax in axes] == [
            "position (µm)",
            "velocity (mm/s)",
            "force (N)",
        ]
        # position drawn in µm: the line holds the data scaled by 1e6
        np.testing.assert_allclose(axes[0].lines[0].get_ydata(), r.position * 1e6)
        np.testing.assert_allclose(axes[2].lines[1].get_ydata(), r.friction)
        # onto given axes: the same figure comes back
        assert r.plot(axes) is fig
    finally:
        plt.close(fig)
