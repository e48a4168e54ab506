"""The whole identification of a log: IDIM-LS, observer and smoother, nonlinear fits."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _validate as check
from ..compensators.config import ObserverConfig
from ..io import Log
from ..stage import MASS_RANGE, Stage
from .crossval import Validation, inverse_dynamics
from .dynamic_fits import fit_gms, fit_lugre
from .estimate import FrictionEstimate, estimate
from .fit_result import MODELS, FitResult, from_idim
from .idim import IDIMResult, idim_ls
from .stribeck_fit import fit_stribeck


@dataclass(frozen=True, eq=False)
class Identification:
    """Mass and friction models identified from a log, with their fits and validation.

    Parameters
    ----------
    log : Log
        The log identified on.
    force_constant : float
        Force per drive unit (N/A; 1 for a force log).
    idim : IDIMResult
        The inverse-dynamic least squares (mass, Coulomb, viscous, offset).
    estimate : FrictionEstimate
        Observer and smoother run with the identified mass.
    fits : dict of str to FitResult
        Every fitted model by name (``coulomb-viscous`` always).
    validations : dict of str to Validation
        Inverse-dynamics cross-validation per model, when a validation log was given.
    """

    log: Log
    force_constant: float
    idim: IDIMResult
    estimate: FrictionEstimate
    fits: dict[str, FitResult]
    validations: dict[str, Validation] = field(default_factory=dict)

    @property
    def mass(self) -> float:
        """Identified mass (kg)."""
        return self.idim.mass

    def validate(self, log: Log) -> Identification:
        """Cross-validate every fitted model on ``log`` by inverse dynamics.

        Parameters
        ----------
        log : Log
            A second log of the same stage (not the one identified on).

        Returns
        -------
        Identification
            A copy with :attr:`validations` filled.
        """
        if not isinstance(log, Log):
            raise ValueError(f"log must be a nanostage.io.Log, got {type(log).__name__}")
        k = None if log.input_kind == "force" else self.force_constant
        out = {
            name: inverse_dynamics(
                log,
                self.mass,
                fit.friction,
                fit.offset,
                self.idim.cutoff_hz,
                force_constant=k,
                order=self.idim.order,
                name=name,
            )
            for name, fit in self.fits.items()
        }
        return Identification(
            self.log, self.force_constant, self.idim, self.estimate, self.fits, out
        )

    def stage(self, model: str = "coulomb-viscous") -> Stage:
        """The identified stage for ``simulate`` and ``reproduce``.

        ``Stage.default()`` with the identified mass, force constant and friction, the
        offset as ``offset_current = -offset / k``, sensor and controller at the log's
        sample rate, the log's position resolution, an ideal DAC and a current limit of
        twice the log's largest drive input.

        Parameters
        ----------
        model : str
            One of the fitted models.

        Returns
        -------
        Stage
            The stage.
        """
        if model not in self.fits:
            raise ValueError(f"model must be one of {', '.join(self.fits)}, got {model!r}")
        fit = self.fits[model]
        rate = float(f"{1.0 / self.log.period:.9g}")  # the mean step, without timestamp jitter
        limit = 2.0 * float(np.max(np.abs(self.log.drive)))
        offset_current = -fit.offset / self.force_constant
        limit = max(limit, 2.0 * abs(offset_current), 1e-9)
        tuning = self.estimate.tuning
        resolution = 0.0 if tuning is None else tuning.resolution
        noise = 0.0 if tuning is None or resolution > 0 else tuning.noise_std
        return Stage.default().replace(
            mass=self.mass,
            force_constant=self.force_constant,
            friction=fit.friction,
            current_limit=limit,
            dac_bits=0,
            sensor_resolution=min(resolution, 1e-3),
            sensor_noise=min(noise, 1e-3),
            sensor_rate=rate,
            control_rate=rate,
            measurement_delay=0,
            substeps=1,
            force_noise=0.0,
            offset_current=offset_current,
            ripple_amplitude=0.0,
        )

    def to_dict(self) -> dict[str, Any]:
        """Everything of ``identification.json`` as plain values.

        Returns
        -------
        dict
            Log, filter, observer, every model's SI parameters with standard errors and
            RMS residual, and the validations.
        """
        from .._version import __version__

        mass = {"value": self.idim.values["mass_kg"], "std_error": self.idim.std_errors["mass_kg"]}
        models = {}
        for name, fit in self.fits.items():
            entry = fit.to_dict()
            if "mass_kg" not in entry["parameters"]:
                entry["parameters"] = {
                    "mass_kg": {**mass, "from": "IDIM-LS"},
                    **entry["parameters"],
                }
            models[name] = entry
        out: dict[str, Any] = {
            "nanostage_version": __version__,
            "log": {
                "source": self.log.source,
                "n_samples": self.log.n_samples,
                "period_s": self.log.period,
                "input": self.log.input_kind,
                "force_constant_n_per_unit": self.force_constant,
            },
            "idim": self.idim.to_dict(),
            "observer": self.estimate.summary().get("tuning")
            or self.estimate.config.to_dict()["observer"],
            "models": models,
        }
        if self.validations:
            out["validation"] = {k: v.to_dict() for k, v in self.validations.items()}
        return _clean(out)

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON (non-finite numbers as null).

        Returns
        -------
        str
            JSON text with a trailing newline.
        """
        return json.dumps(self.to_dict(), indent=2) + "\n"


def _clean(obj):
    """JSON-safe copy: non-finite floats become None, numpy scalars plain numbers."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def identify(
    log: Log,
    *,
    models: tuple[str, ...] = MODELS,
    force_constant: float | None = None,
    cutoff_hz: float | None = None,
    velocity_threshold: float | None = None,
    decimate: int = 1,
    observer_config: ObserverConfig | None = None,
    validation_log: Log | None = None,
    progress: Callable[[str], None] | None = None,
    ready: Callable[[str, Any], None] | None = None,
) -> Identification:
    """Identify mass and friction from a log; optionally cross-validate on a second log.

    1. IDIM-LS (:func:`~nanostage.identify.idim_ls`): mass, viscous, Coulomb, offset;
    2. the observer and the RTS smoother with the identified mass
       (:func:`~nanostage.identify.estimate`);
    3. nonlinear fits of the requested models to the smoothed friction
       (:mod:`~nanostage.identify.stribeck_fit`, :mod:`~nanostage.identify.dynamic_fits`;
       LuGre and GMS start from the Stribeck fit).

    Parameters
    ----------
    log : Log
        The measured log.
    models : tuple of str
        Models to fit, from ``coulomb-viscous``, ``stribeck``, ``lugre``, ``gms``
        (``coulomb-viscous`` is always included).
    force_constant : float, optional
        Force constant (N/A), required for a current log.
    cutoff_hz : float, optional
        Derivative-filter cutoff (Hz); the documented rule if omitted.
    velocity_threshold : float, optional
        IDIM-LS speed threshold (m/s); 1 % of the largest speed if omitted.
    decimate : int
        IDIM-LS decimation factor.
    observer_config : ObserverConfig, optional
        Observer tuning; derived from the log if omitted.
    validation_log : Log, optional
        A second log for the inverse-dynamics cross-validation.
    progress : callable, optional
        Called with a short text (``"IDIM-LS"``, ``"observer and RTS smoother"``, ...)
        as each step starts.
    ready : callable, optional
        Called as ``ready(name, result)`` as soon as each part exists: ``"idim"``
        (:class:`IDIMResult`), ``"estimate"`` (:class:`FrictionEstimate`), then each fit
        under its model name (:class:`FitResult`), so that a caller can start on it (the
        CLI draws its figures) while the rest runs. GMS is fitted before LuGre, the
        longer fit; both start from the Stribeck fit and neither depends on the other.

    Returns
    -------
    Identification
        Parameters, fits and (with ``validation_log``) validation errors.
    """
    if not isinstance(log, Log):
        raise ValueError(f"log must be a nanostage.io.Log, got {type(log).__name__}")
    unknown = [m for m in models if m not in MODELS]
    if unknown:
        raise ValueError(f"models must be among {', '.join(MODELS)}, got {unknown[0]!r}")
    say = progress or (lambda text: None)
    done = ready or (lambda name, result: None)
    say(f"IDIM-LS on {log.n_samples} samples")
    idim = idim_ls(
        log,
        force_constant=force_constant,
        cutoff_hz=cutoff_hz,
        velocity_threshold=velocity_threshold,
        decimate=decimate,
    )
    if idim.mass <= 0:
        raise ValueError(
            f"IDIM-LS found a mass of {idim.mass:.4g} kg (<= 0): the log does not excite the "
            "inertia; it needs accelerations"
        )
    if not MASS_RANGE[0] <= idim.mass <= MASS_RANGE[1]:
        raise ValueError(
            f"IDIM-LS found a mass of {idim.mass:.4g} kg, outside the range of a stage "
            f"[{MASS_RANGE[0]:g}, {MASS_RANGE[1]:g}] kg: check the units of the position, "
            "time and force columns (a position in nm read as m makes the mass 1e9 times "
            "too small)"
        )
    done("idim", idim)
    k = 1.0 if log.input_kind == "force" else check.positive("force_constant", force_constant)
    say("observer and RTS smoother")
    est = estimate(log, idim.mass, None if log.input_kind == "force" else k, observer_config)
    done("estimate", est)
    found: dict[str, FitResult] = {"coulomb-viscous": from_idim(idim)}
    done("coulomb-viscous", found["coulomb-viscous"])
    wanted = set(models)
    if wanted & {"stribeck", "lugre", "gms"}:
        say("Stribeck fit")
        strib = fit_stribeck(est, idim)
        if "stribeck" in wanted:
            found["stribeck"] = strib
            done("stribeck", strib)
        for name, fit, label in (("gms", fit_gms, "GMS"), ("lugre", fit_lugre, "LuGre")):
            if name in wanted:
                say(f"{label} fit")
                found[name] = fit(est, strib)
                done(name, found[name])
    fits = {name: found[name] for name in MODELS if name in found}
    result = Identification(log, k, idim, est, fits)
    if validation_log is not None:
        say(f"cross-validation on {validation_log.n_samples} samples")
        result = result.validate(validation_log)
    return result


def _fmt(value: float, err: float | None) -> str:
    if err is None or not math.isfinite(err):
        return f"{value:.6g} | not identified"
    return f"{value:.6g} | {err:.3g}"


def report_markdown(ident: Identification, figures: dict[str, str], stage_model: str) -> str:
    """The identification report (Markdown) with its figures.

    Parameters
    ----------
    ident : Identification
        The result.
    figures : dict of str to str
        Caption to file name of the figures written beside the report.
    stage_model : str
        The model written to ``stage.toml``.

    Returns
    -------
    str
        Markdown text.
    """
    d = ident.to_dict()
    lines = [
        "# nanostage identification report",
        "",
        f"Log: `{ident.log.source}`, {ident.log.n_samples} samples at "
        f"{1 / ident.log.period:g} Hz, input {ident.log.input_kind}.",
        "",
        f"Derivative filter: Butterworth order {ident.idim.order}, zero phase, cutoff "
        f"{ident.idim.cutoff_hz:.4g} Hz ({d['idim']['filter']['rule']}); samples slower than "
        f"{ident.idim.velocity_threshold:.3g} m/s left out of IDIM-LS.",
        "",
        f"Observer: Q = {list(ident.estimate.config.Q)}, R = {ident.estimate.config.R:.4g} m^2.",
        "",
        f"`stage.toml` holds the **{stage_model}** model.",
        "",
    ]
    for name, fit in ident.fits.items():
        lines += [
            f"## {name}",
            "",
            f"{fit.method}; RMS residual {fit.rms_residual:.4g} N over {fit.n_samples} samples"
            + (f"; on a bound: {', '.join(fit.at_bound)}" if fit.at_bound else "")
            + ".",
            "",
            "| parameter | value | standard error |",
            "|---|---|---|",
        ]
        params = d["models"][name]["parameters"]
        for key, entry in params.items():
            lines.append(f"| `{key}` | {_fmt(entry['value'], entry['std_error'])} |")
        lines.append("")
    if ident.validations:
        lines += [
            "## Cross-validation (inverse dynamics)",
            "",
            "Force predicted from the validation log's measured motion, "
            "`M ddq + F_model(dq) + offset`, against the measured force.",
            "",
            "| model | RMS error (N) | relative error (%) | fit (%) | RMS error vs low-passed "
            "force (N) |",
            "|---|---|---|---|---|",
        ]
        for name, val in ident.validations.items():
            lines.append(
                f"| {name} | {val.rms_error:.4g} | {100 * val.relative_error:.3f} | "
                f"{val.fit_percent:.2f} | {val.rms_error_filtered:.4g} |"
            )
        lines += ["", f"Validation log: `{next(iter(ident.validations.values())).source}`", ""]
    lines += ["## Figures", ""]
    for caption, fname in figures.items():
        lines += [f"### {caption}", "", f"![{caption}]({fname})", ""]
    return "\n".join(lines)
