"""The comparison as a study (the protocol of :mod:`nanostage.studies._study`)."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...io import atomic_write_text
from ...parallel import parallel_map
from ...report.html import Figure, Section, escape, params, table
from .._study import Setup
from ..controllers import compensator_kinds
from .figures import error_figure, nrmse_figure
from .margins import MARGIN_COLUMNS, loop_margins, margins_csv
from .runs import TRAJECTORIES, CompareOutcome, cases, run_case

COLUMNS = (
    "compensator",
    "trajectory",
    "frequency_hz",
    "amplitude_nm",
    "nrmse_percent",
    "rms_error_nm",
    "peak_error_nm",
    "stable",
)


@dataclass
class CompareStudy:
    """Every compensator asked for on every trajectory, PID and compensator designed on
    ``setup.stage``, simulated on ``setup.plant``.

    Parameters
    ----------
    compensators : tuple of str
        Kinds (``"none"`` is the PID alone); every kind if omitted.
    trajectories : tuple of str
        Of :data:`~nanostage.studies.compare.runs.TRAJECTORIES`.
    sines : tuple of (float, float), optional
        ``(frequency_hz, amplitude_m)`` of the sine grid; the paper's if omitted.
    name : str
        The study's name among the studies (its key in the results).
    """

    compensators: tuple[str, ...] = field(default_factory=compensator_kinds)
    trajectories: tuple[str, ...] = TRAJECTORIES
    sines: tuple[tuple[float, float], ...] | None = None
    name: str = "compare"

    def __post_init__(self) -> None:
        known = compensator_kinds()
        for kind in self.compensators:
            if kind not in known:
                raise ValueError(f"compensator must be one of {', '.join(known)}, got {kind!r}")
        for traj in self.trajectories:
            if traj not in TRAJECTORIES:
                raise ValueError(
                    f"trajectory must be one of {', '.join(TRAJECTORIES)}, got {traj!r}"
                )

    @property
    def steps(self) -> int:
        """Progress steps: one per run."""
        per = (len(self.sines or ()) or 12) if "sine-grid" in self.trajectories else 0
        return len(self.compensators) * (per + ("linear" in self.trajectories))

    def run(self, setup: Setup) -> CompareResult:
        """Run every case (in parallel, :func:`nanostage.parallel.parallel_map`).

        Parameters
        ----------
        setup : Setup
            Nominal stage, plant, PID bandwidth, seed, workers, progress.

        Returns
        -------
        CompareResult
            The outcomes in case order.
        """
        plant = setup.plant or setup.stage
        todo = cases(
            self.compensators,
            self.trajectories,
            setup.stage,
            plant,
            setup.bandwidth_hz,
            setup.seed,
            self.sines,
            pid_options=setup.pid_options,
        )

        def tick(o: CompareOutcome) -> None:
            if setup.progress is not None:
                setup.progress(f"{o.case.compensator} {o.case.trajectory}")

        outcomes = parallel_map(
            run_case, todo, executor=setup.executor, workers=setup.workers, progress=tick
        )
        margins = loop_margins(
            self.compensators, setup.stage, setup.bandwidth_hz, setup.pid_options
        )
        return CompareResult(outcomes, setup, margins)


@dataclass
class CompareResult:
    """Outcomes of :class:`CompareStudy`.

    Parameters
    ----------
    outcomes : list of CompareOutcome
        One per case.
    setup : Setup
        What they ran with.
    margins : list of dict
        Loop margins of each compensator on the nominal stage
        (:func:`~nanostage.studies.compare.margins.loop_margins`), one row per loop.
    """

    outcomes: list[CompareOutcome]
    setup: Setup
    margins: list[dict[str, Any]] = field(default_factory=list)

    def rows(self) -> list[dict[str, Any]]:
        """The compare.csv rows.

        Returns
        -------
        list of dict
            One per run, the :data:`COLUMNS` as keys.
        """
        return [o.row() for o in self.outcomes]

    def csv_text(self) -> str:
        """compare.csv as text.

        Returns
        -------
        str
            The header (:data:`COLUMNS`) and one line per run.
        """
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in self.rows():
            writer.writerow(
                {k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()}
            )
        return buf.getvalue()

    def geo_mean(self) -> dict[str, float]:
        """Geometric-mean NRMSE per compensator over its stable runs.

        Returns
        -------
        dict of str to float
            Compensator kind to NRMSE (%), NaN where no run was stable.
        """
        out: dict[str, list[float]] = {}
        for o in self.outcomes:
            out.setdefault(o.case.compensator, [])
            if o.stable and o.nrmse_percent > 0:
                out[o.case.compensator].append(math.log(o.nrmse_percent))
        return {k: (math.exp(sum(v) / len(v)) if v else math.nan) for k, v in out.items()}

    def summary(self) -> dict[str, Any]:
        """Entries of summary.json.

        Returns
        -------
        dict
            The rows, the geometric means and the loop margins.
        """
        geo = {k: (None if v != v else v) for k, v in self.geo_mean().items()}
        return {
            "compare": {
                "rows": self.rows(),
                "geo_mean_nrmse_percent": geo,
                "loop_margins": self.margins,
            }
        }

    def save(self, out: Path) -> Section:
        """Write compare.csv, margins.csv and the two figures into ``out``; the report
        section.

        Parameters
        ----------
        out : pathlib.Path
            An existing folder.

        Returns
        -------
        Section
            Table of every run, the geometric means, the loop margins, the figures.
        """
        atomic_write_text(out / "compare.csv", self.csv_text())
        atomic_write_text(out / "margins.csv", margins_csv(self.margins))
        figs = (
            Figure(
                "compare-nrmse",
                nrmse_figure(self.outcomes, out / "compare_nrmse.png"),
                "NRMSE of every compensator on every trajectory (log scale).",
            ),
            Figure(
                "compare-errors",
                error_figure(self.outcomes, out / "compare_errors.png"),
                "Tracking errors of the headline sine and the linear move, overlaid.",
            ),
        )
        stage = self.setup.stage
        plant = self.setup.plant or stage
        setting = params(
            [
                ("PID crossover", f"{self.setup.bandwidth_hz:g} Hz"),
                ("seed", str(self.setup.seed)),
                (
                    "nominal mass / force constant",
                    f"{stage.mass:g} kg / {stage.force_constant:g} N/A",
                ),
                ("nominal friction", type(stage.friction).__name__),
                ("plant friction", type(plant.friction).__name__),
            ]
        )
        geo = self.geo_mean()
        geo_rows = [[(escape(k), ""), (escape(f"{v:.4g}"), "num")] for k, v in geo.items()]
        rows = [
            [
                (escape(r["compensator"]), ""),
                (escape(r["trajectory"]), ""),
                (escape(f"{r['frequency_hz']:g}"), "num"),
                (escape(f"{r['amplitude_nm']:g}"), "num"),
                (escape(f"{r['nrmse_percent']:.4g}"), "num"),
                (escape(f"{r['rms_error_nm']:.4g}"), "num"),
                (escape(f"{r['peak_error_nm']:.4g}"), "num"),
                (escape("yes" if r["stable"] else "NO"), ""),
            ]
            for r in self.rows()
        ]
        body = "\n".join(
            [
                "<p>Every compensator on the same PID, designed on the nominal stage; the "
                "observers' bandwidths are matched to the Kalman observer's (the -3 dB "
                "frequency of a force disturbance to the estimate). NRMSE after the first "
                "sine period, over the whole linear move.</p>",
                setting,
                "<h3>Geometric-mean NRMSE over the runs (stable runs)</h3>",
                table("compare-geo", ["compensator", "NRMSE (%)"], geo_rows),
                "<h3>Loop margins on the nominal stage</h3>",
                "<p>The sampled loop of each compensator's linear form with the PID "
                "(nanostage.analysis, docs/analysis.md): the Kalman kinds at their "
                "stationary gain (velocity- and reference-scaled R frozen at each speed, "
                "the innovation-adaptive laws at their prior R), DOB and ESO as they are, "
                "the model feedforward outside the loop (the PID's loop). margins.csv "
                "holds the same rows.</p>",
                table("compare-margins", list(MARGIN_COLUMNS), self._margin_rows()),
                "<h3>Every run</h3>",
                table("compare-runs", list(COLUMNS), rows),
            ]
        )
        return Section("Friction compensators compared", body, figs)

    def _margin_rows(self) -> list[list[tuple[str, str]]]:
        """The margins table's cells."""
        rows = []
        for r in self.margins:
            cells = [(escape(str(r["compensator"])), ""), (escape(str(r["loop"])), "")]
            for key in MARGIN_COLUMNS[2:]:
                v = r[key]
                if isinstance(v, bool):
                    cells.append((escape("yes" if v else "NO"), ""))
                else:
                    cells.append((escape("-" if v is None else f"{v:.4g}"), "num"))
            rows.append(cells)
        return rows
