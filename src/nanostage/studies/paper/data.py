"""The founding paper's experiments as data: trajectories, metric windows, reported results.

A. Amthor, S. Zschaeck, C. Ament, "Position control on nanometer scale based on an adaptive
friction compensation scheme" (TU Ilmenau). Values quoted from the paper are marked as such;
everything else is nanostage's choice and says so.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..controllers import DEFAULT_BANDWIDTH_HZ  # noqa: F401 - the paper study's default

#: sine frequencies (Hz) and amplitudes (m) of the paper's sweep (Figs. 6 and 7)
SINE_FREQUENCIES_HZ = (0.5, 1.0, 1.5)
SINE_AMPLITUDES_M = (1e-6, 2e-6, 5e-6, 1e-5)

#: the paper's linear move: 10,000,000 nm with return, jerk-limited (Fig. 3)
LINEAR_DISTANCE_M = 1e-2
LINEAR_MAX_VELOCITY = 4e-4  # m/s (400,000 nm/s)
LINEAR_MAX_ACCELERATION = 2e-3  # m/s^2 (2,000,000 nm/s^2)
LINEAR_MAX_JERK = 3e-4  # m/s^3 (300,000 nm/s^3)
#: rest at the start, at the target and at the end (s): nanostage's choice
LINEAR_DWELL_S = 1.0

#: sine runs: one start-up period, then the evaluated periods (nanostage's choice)
SINE_STARTUP_PERIODS = 1
SINE_EVALUATED_PERIODS = 2


@dataclass(frozen=True)
class PaperResult:
    """A figure the paper reports, with where it stands in the paper.

    Parameters
    ----------
    key : str
        Short identifier.
    description : str
        What is measured.
    value : float or None
        The reported number (None for a qualitative result).
    unit : str
        Unit of ``value``.
    source : str
        Figure or section of the paper.
    """

    key: str
    description: str
    value: float | None
    unit: str
    source: str


#: what the paper reports, with the figure it shows it in (the paper has Figs. 1-10 and
#: no table; the numbers 8.42 % and 0.56 % are quoted beside Figs. 4 and 5)
PAPER_RESULTS = (
    PaperResult("sine_pid", "NRMSE, PID alone, 0.5 Hz / 2000 nm", 8.42, "%", "Fig. 4"),
    PaperResult("sine_kf", "NRMSE, PID + observer, 0.5 Hz / 2000 nm", 0.56, "%", "Fig. 5"),
    PaperResult(
        "sine_ratio",
        "NRMSE ratio PID / PID + observer at 0.5 Hz / 2000 nm",
        15.0,
        "x",
        "Figs. 4-5 (8.42 / 0.56)",
    ),
    PaperResult(
        "sine_error_amplitude_ratio",
        "tracking-error amplitude ratio PID / PID + observer at 0.5 Hz / 2000 nm",
        10.0,
        "x",
        "Figs. 4-5 (about 10x)",
    ),
    PaperResult(
        "linear_pid_peak",
        "PID alone, linear move: peak error, at the motion reversals",
        2000.0,
        "nm",
        "Fig. 8 (almost 2000 nm)",
    ),
    PaperResult(
        "linear_ratio_adaptive",
        "NRMSE ratio PID / PID + observer (adaptive R), linear move",
        20.0,
        "x",
        "Figs. 8 and 10 (nearly 20x)",
    ),
    PaperResult("trend_pid_amplitude", "PID NRMSE falls with the amplitude", None, "", "Fig. 6"),
    PaperResult(
        "trend_pid_frequency", "PID NRMSE barely depends on the frequency", None, "", "Fig. 6"
    ),
    PaperResult(
        "trend_kf_amplitude",
        "with the observer NRMSE falls with the amplitude",
        None,
        "",
        "Fig. 7",
    ),
    PaperResult(
        "trend_kf_frequency",
        "with the observer NRMSE rises slightly with the frequency (observer bandwidth)",
        None,
        "",
        "Fig. 7",
    ),
    PaperResult(
        "constant_r_oscillation",
        "constant R: oscillation around 6,000 nm of error "
        "at near-constant velocity (stick-slip, growing measurement noise); cured by "
        "scaling R with the velocity",
        6000.0,
        "nm",
        "Fig. 9",
    ),
)
