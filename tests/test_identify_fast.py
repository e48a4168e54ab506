"""The identification's speed-ups change no bit of its results.

- :func:`nanostage.identify._kernels.lugre_states` against the simulator's compiled
  LuGre step (:func:`nanostage.friction.response`, bit for bit) and against the
  equations of Canudas de Wit et al. 1995, eqs. 2-4 (``tests/naive.py``'s twin);
- the remembered simulations of the dynamic fits against a fresh ``response`` for every
  trial point, and a whole LuGre and GMS fit with and without them;
- :func:`nanostage.identify.identify`'s ``ready`` hook: every part once, as it exists.
"""

from __future__ import annotations

import numpy as np
import pytest

from naive import LuGreTwin
from nanostage.friction import GMS, LuGre, response
from nanostage.identify import _kernels, dynamic_fits, fit_gms, fit_lugre, fit_stribeck, identify
from nanostage.identify.dynamic_fits import _Responses
from nanostage.identify.fit_result import MODELS
from test_identify import T, fake_estimate, idim_start, reversing_velocity, zoh_log

LUGRES = [
    LuGre(2e5, 150.0, 25.0, 2.0, 2.5, 3e-3),  # delta 2: the square, not pow
    LuGre(1.2e6, 2318.0, 355.0, 5.6e-6, 16.0, 0.093, 3.0774829474066756),  # EMPS-like
    LuGre(5e4, 0.0, 0.0, 1.0, 1.0, 1e-3, 1.0),  # flat curve Fs = Fc, no damping
]


def velocity(n=3000, seed=1):
    """Reversals, exact zeros (sticking) and a random part."""
    v = reversing_velocity(n, vmax=5e-3)
    v[::97] = 0.0
    return v + 1e-4 * np.random.default_rng(seed).standard_normal(n) * (v != 0)


def force_from_states(p, z, zdot, v):
    # F = sigma0 z + sigma1 dz/dt + sigma2 v, in step_lugre's order
    return p[0] * z + p[1] * zdot + p[2] * v


@pytest.mark.kernel
@pytest.mark.parametrize("model", LUGRES)
def test_lugre_states_give_the_simulators_force_bit_for_bit(model):
    v = velocity()
    z, zdot = np.empty_like(v), np.empty_like(v)
    _kernels.lugre_states(model.pack(), v, T, z, zdot)
    assert np.array_equal(force_from_states(model.pack(), z, zdot, v), response(model, v, T))
    # the equations themselves (Canudas de Wit et al. 1995, eqs. 2-4, z exact for held v)
    twin = LuGreTwin(*model.pack())
    expect_z, expect_zdot = [], []
    for vk in v[:500]:
        twin.step(vk, np.nan, T)
        expect_z.append(twin.z)
        expect_zdot.append(vk - model.bristle_stiffness * abs(vk) / _g(model, vk) * twin.z)
    scale = max(np.abs(z[:500]).max(), 1e-300)
    np.testing.assert_allclose(z[:500], expect_z, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(zdot[:500], expect_zdot, rtol=1e-9, atol=1e-12 * np.abs(v).max())


def _g(model, v):
    fc, fs = model.coulomb_force, model.static_force
    return fc + (fs - fc) * np.exp(-(abs(v / model.stribeck_velocity) ** model.stribeck_exponent))


def test_remembered_responses_equal_a_new_simulation_each():
    v = np.ascontiguousarray(velocity())
    responses = _Responses(v, T)
    base = LUGRES[1]
    p = dict(
        bristle_stiffness=base.bristle_stiffness,
        bristle_damping=base.bristle_damping,
        viscous_coefficient=base.viscous_coefficient,
        coulomb_force=base.coulomb_force,
        static_force=base.static_force,
        stribeck_velocity=base.stribeck_velocity,
        stribeck_exponent=base.stribeck_exponent,
    )
    trials = [
        base,
        LuGre(**{**p, "bristle_damping": p["bristle_damping"] * (1 + 1e-6)}),
        LuGre(**{**p, "viscous_coefficient": p["viscous_coefficient"] + 1e-4}),
        base,  # only the offset moved
        LuGre(**{**p, "bristle_stiffness": p["bristle_stiffness"] * (1 + 1e-6)}),
        LuGre(**{**p, "stribeck_exponent": 2.0}),
    ]
    for model in trials:
        assert np.array_equal(responses(model), response(model, v, T))
    assert responses.simulations == 3  # base, sigma0 moved, delta moved
    gms = GMS.from_presliding(2.0, 2.4, 2e-5, n_elements=4, stribeck_velocity=3e-3)
    for _ in range(2):
        assert np.array_equal(responses(gms), response(gms, v, T))
    assert responses.simulations == 4


def _fresh(self, model):
    """The dynamic fits' evaluation before the speed-up: one simulation per trial."""
    return response(model, self.v, self.dt)


@pytest.mark.parametrize("fit", [fit_lugre, fit_gms])
def test_fits_are_bit_identical_with_and_without_remembered_simulations(fit, monkeypatch):
    true = LuGre(2e5, 150.0, 25.0, 2.0, 2.5, 3e-3, 1.6)
    v = reversing_velocity(2000, vmax=5e-3)
    noise = 0.02 * np.random.default_rng(3).standard_normal(v.size)
    est = fake_estimate(v, response(true, v, T) - 0.2 + noise, R=(1e-7) ** 2)
    strib = fit_stribeck(est, idim_start(est))
    fast = fit(est, strib, max_nfev=40)
    monkeypatch.setattr(dynamic_fits._Responses, "__call__", _fresh)
    slow = fit(est, strib, max_nfev=40)
    assert fast.values == slow.values
    assert fast.std_errors == slow.std_errors
    assert fast.rms_residual == slow.rms_residual
    assert np.array_equal(fast.model, slow.model)


@pytest.fixture(scope="module")
def small_run():
    """identify() on a short synthetic log, split for validation, with its ready calls."""
    log, _ = zoh_log(3000)
    a, b = log.split(0.5)
    seen = []
    ident = identify(
        a,
        models=MODELS,
        validation_log=b,
        ready=lambda name, result: seen.append((name, type(result).__name__)),
    )
    return ident, seen


def test_identify_hands_over_each_part_once_as_it_exists(small_run):
    ident, seen = small_run
    assert [name for name, _ in seen] == [
        "idim",
        "estimate",
        "coulomb-viscous",
        "stribeck",
        "gms",
        "lugre",
    ]
    assert dict(seen)["idim"] == "IDIMResult" and dict(seen)["estimate"] == "FrictionEstimate"
    # the fits keep their documented order whatever order they ran in
    assert tuple(ident.fits) == MODELS


def test_titles_given_their_height_land_where_matplotlib_puts_them(small_run, monkeypatch):
    # figures.TITLE_Y skips matplotlib's own title placement (Axes._update_title_position);
    # the PNG must be the one matplotlib's placement gives (y=None: placed by matplotlib)
    from nanostage.cli._identify import _draw
    from nanostage.identify import figures

    ident, _ = small_run
    est = ident.estimate
    jobs = [
        (figures.plot_idim, (ident.idim,)),
        (figures.plot_stribeck, (est, ident.fits)),
        (figures.plot_presliding, (est,)),
        (figures.plot_friction_time, (est,)),
        (figures.plot_dynamic_fit, (ident.fits["lugre"],)),
        (figures.plot_validation, (ident.validations,)),
    ]
    given = [_draw(job) for job in jobs]
    monkeypatch.setattr(figures, "TITLE_Y", None)
    assert [_draw(job) for job in jobs] == given


def test_cli_identify_writes_the_same_bytes_with_and_without_its_figure_worker(
    tmp_path, monkeypatch
):
    # the forked worker (log, figures) against everything in this process (no fork):
    # every file the same bytes but run.json (the time of the run)
    from nanostage import parallel
    from nanostage.cli import main
    from test_identify import write_csv

    log, _ = zoh_log(n=3000)
    path = write_csv(tmp_path / "a.csv", log)

    def run(out):
        argv = ["identify", str(path), "--position-column", "qm", "--force-column", "vir"]
        argv += ["--force-scale", "35.15", "--validate-split", "0.5", "--out", str(out)]
        assert main(argv) == 0
        return {p.name: p.read_bytes() for p in out.iterdir() if p.name != "run.json"}

    forked = run(tmp_path / "forked")
    monkeypatch.setattr(parallel, "can_fork", lambda: False)
    here = run(tmp_path / "here")
    assert len(forked) == 11 and here == forked
