"""What a tuning returns: every candidate evaluated and the best, written as files."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..._version import __version__
from ...compensators import CompensatorConfig, ObserverConfig, VelocityScaledR
from ...compensators.space import SearchSpace
from ...io import atomic_write_text, staged_directory
from ...report.html import Figure, Section, escape, table

#: objective of an unstable candidate (log10 of 1000 % NRMSE)
UNSTABLE_PENALTY = 3.0


@dataclass(frozen=True)
class Evaluation:
    """One candidate of the search.

    Parameters
    ----------
    index : int
        Evaluation number, from 0.
    config : ObserverConfig
        The candidate.
    objective : float
        Mean ``log10`` NRMSE (or the penalty).
    mean_nrmse_percent : float
        Geometric-mean NRMSE (%), ``10**objective``.
    stable : bool
        Whether every run was stable (False for a candidate the analysis rejected).
    rejected : str
        Why the loop analysis rejected it, unsimulated ("" if it was admitted).
    parameters : dict
        The searched parameters' values (:mod:`nanostage.compensators.space`); empty for
        the paper's observer pair, whose values are ``config``'s.
    """

    index: int
    config: ObserverConfig | CompensatorConfig
    objective: float
    mean_nrmse_percent: float
    stable: bool
    rejected: str = ""
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    Parameters
    ----------
    best : ObserverConfig or CompensatorConfig
        The best stable candidate (an :class:`ObserverConfig` for the Kalman kinds).
    start : ObserverConfig or CompensatorConfig
        Where the search started (the paper's tuning by default, with ``Q_F`` lowered
        where the loop analysis rejected it: ``extra["start_q_f_lowered_decades"]``).
    history : list of Evaluation
        Every evaluation in order.
    trajectories : tuple of str
        The trajectory sets tuned on.
    bandwidth_hz : float
        PID crossover used.
    wall_time_s : float
        Wall time of the search (s).
    budget : int
        Evaluations allowed.
    seed : int
        Noise seed of the simulations.
    extra : dict
        Observer bandwidths of ``start`` and ``best`` on the stage.
    compensator : str
        The kind tuned; ``"kalman"`` is the paper's observer pair (constant R on the
        sines, the velocity-scaled R on the linear move).
    space : SearchSpace, optional
        The kind's search space (None for the paper's pair).
    """

    best: ObserverConfig | CompensatorConfig
    start: ObserverConfig | CompensatorConfig
    history: list[Evaluation]
    trajectories: tuple[str, ...]
    bandwidth_hz: float
    wall_time_s: float
    budget: int = 0
    seed: int = 0
    extra: dict[str, Any] = field(default_factory=dict)
    compensator: str = "kalman"
    space: SearchSpace | None = field(default=None, repr=False, compare=False)

    @property
    def file_name(self) -> str:
        """``observer.toml`` for the Kalman kinds, ``compensator.toml`` otherwise."""
        return "observer.toml" if isinstance(self.best, ObserverConfig) else "compensator.toml"

    @property
    def best_evaluation(self) -> Evaluation:
        """The evaluation of :attr:`best`."""
        stable = [e for e in self.history if e.stable] or self.history
        return min(stable, key=lambda e: e.objective)

    @property
    def start_evaluation(self) -> Evaluation:
        """The first evaluation (the starting point)."""
        return self.history[0]

    def comparison(self) -> list[dict[str, Any]]:
        """Tuned against starting values, parameter by parameter.

        Returns
        -------
        list of dict
            ``parameter, unit, start, tuned``.
        """
        if self.space is not None:
            return self._space_comparison(self.space)
        names = ("Q_x", "Q_v", "Q_F", "Q_dF")
        units = ("m^2", "m^2/s^2", "N^2", "N^2/s^2")
        rows = [
            {"parameter": n, "unit": u, "start": a, "tuned": b}
            for n, u, a, b in zip(names, units, self.start.Q, self.best.Q, strict=True)
        ]
        rows.append({"parameter": "R", "unit": "m^2", "start": self.start.R, "tuned": self.best.R})
        for label, cfg in (("start", self.start), ("tuned", self.best)):
            sched = cfg.r_schedule
            if isinstance(sched, VelocityScaledR):
                for key in ("reference_velocity", "exponent"):
                    row = next((r for r in rows if r["parameter"] == key), None)
                    if row is None:
                        row = {
                            "parameter": key,
                            "unit": "m/s" if key[0] == "r" else "",
                            "start": None,
                            "tuned": None,
                        }
                        rows.append(row)
                    row[label] = getattr(sched, key)
        return rows + self._outcome_rows()

    def _outcome_rows(self) -> list[dict[str, Any]]:
        """The objective and the observer bandwidth, start against tuned."""
        return [
            {
                "parameter": "geometric-mean NRMSE",
                "unit": "%",
                "start": self.start_evaluation.mean_nrmse_percent,
                "tuned": self.best_evaluation.mean_nrmse_percent,
            },
            {
                "parameter": "observer bandwidth",
                "unit": "Hz",
                "start": self.extra.get("start_bandwidth_hz"),
                "tuned": self.extra.get("best_bandwidth_hz"),
            },
        ]

    def _space_comparison(self, space: SearchSpace) -> list[dict[str, Any]]:
        start, best = self.start_evaluation.parameters, self.best_evaluation.parameters
        rows = [
            {"parameter": p.name, "unit": p.unit, "start": start[p.name], "tuned": best[p.name]}
            for p in space.parameters
        ]
        if isinstance(self.best, ObserverConfig):
            rows.append(
                {
                    "parameter": "R (held)",
                    "unit": "m^2",
                    "start": self.start.R,
                    "tuned": self.best.R,
                }
            )
        return rows + self._outcome_rows()

    def record(self) -> dict[str, Any]:
        """The contents of ``tune.json``: settings, the comparison and the history.

        Returns
        -------
        dict
            JSON-ready.
        """
        return {
            "nanostage_version": __version__,
            "compensator": self.compensator,
            "trajectories": list(self.trajectories),
            "budget": self.budget,
            "seed": self.seed,
            "bandwidth_hz": self.bandwidth_hz,
            "objective": "geometric mean of the NRMSE over the runs (mean log10 NRMSE)",
            "comparison": self.comparison(),
            "history": [
                {
                    "index": e.index,
                    "mean_nrmse_percent": e.mean_nrmse_percent,
                    "stable": e.stable,
                    "rejected_by_analysis": e.rejected or None,
                    **(
                        {"parameters": dict(e.parameters)}
                        if self.space is not None
                        else {"Q": list(e.config.Q)}
                    ),
                }
                for e in self.history
            ],
            **self.extra,
        }

    def summary(self) -> dict[str, Any]:
        """The search's entries of a summary: :meth:`record` without the version.

        Returns
        -------
        dict
            JSON-ready.
        """
        return {k: v for k, v in self.record().items() if k != "nanostage_version"}

    def publish(self, out: Path | None) -> TuneResult:
        """:meth:`save` into ``out`` all or nothing (a staged folder); nothing if None.

        Parameters
        ----------
        out : pathlib.Path or None
            The output folder.

        Returns
        -------
        TuneResult
            ``self``.
        """
        if out is not None:
            with staged_directory(out, meta={"wall_time_s": self.wall_time_s}) as staged:
                self.save(staged)
        return self

    def save(self, out: Path) -> Section:
        """Write :attr:`file_name`, ``tune.json`` and ``convergence.png`` into ``out``.

        Parameters
        ----------
        out : pathlib.Path
            Folder (created if missing).

        Returns
        -------
        Section
            The comparison table and the convergence figure.
        """
        from .figures import save_convergence

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        self.best.to_toml(out / self.file_name)
        atomic_write_text(out / "tune.json", json.dumps(self.record(), indent=2) + "\n")
        path = save_convergence(self, out / "convergence.png")
        rows = [
            [(escape(r["parameter"]), ""), (escape(r["unit"]), "")]
            + [(escape("-" if r[k] is None else f"{r[k]:.4g}"), "num") for k in ("start", "tuned")]
            for r in self.comparison()
        ]
        body = table("tune-table", ("parameter", "unit", "start", "tuned"), rows)
        caption = "Objective of every candidate and the best so far."
        title = "Observer tuning" if self.space is None else f"Tuning of {self.compensator}"
        return Section(title, body, (Figure("convergence", path, caption),))
