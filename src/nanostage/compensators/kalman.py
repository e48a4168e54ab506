"""Kalman-filter friction observer on the state ``[x, v, F, dF/dt]``, the first
compensator: its model is in :mod:`.kalman_model`, its compiled step in
:mod:`._kernels.kalman`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import Compensator
from ._kernels import kalman as _kk
from .kalman_model import as_covariance, discretize, stationary_prior
from .schedules import (
    SCHEDULES,
    ConstantR,
    CovarianceMatchingR,
    ReferenceScaledR,
    RSchedule,
    SageHusaR,
    VelocityScaledR,
    pack_schedule,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..stage import Stage

# The paper's tuning in nm, nm/s, nN, nN/s (all variances): multiply by 1e-18 for SI.
PAPER_Q_NM = (100.0, 1e20, 1e35, 1e20)
PAPER_R_NM = 1e27
NM2_TO_M2 = 1e-18
#: measurement variance (m^2) of a stage whose sensor has neither noise nor quantisation
#: (1 pm standard deviation): the physical tuning needs a positive R
R_IDEAL_SENSOR = 1e-24


@dataclass(frozen=True, eq=False)
class KalmanFrictionObserver(Compensator):
    """Kalman-filter friction observer; its friction estimate is fed forward.

    State ``[x, v, F, dF/dt]`` (m, m/s, N, N/s), input the motor current ``i`` (A),
    measurement the position, ``H = [1, 0, 0, 0]``. Each control period ``k``:
    predict with the current applied over the previous period, ``u_{k-1}``, then update
    with the position sample ``z_k``:

    ``x- = F x + B u_{k-1}``, ``P- = F P F' + Q``,
    ``K = P- H' / (H P- H' + R_k)``, ``x = x- + K (z_k - H x-)``,
    ``P = (I - K H) P- (I - K H)' + K R_k K'`` (Joseph form).

    The compensation current is ``i_ff = F_hat / k_A``. Internally the filter runs on
    states scaled by ``d = sqrt(diag(Q))``, an exact similarity transform (gain and
    estimates are unchanged), which keeps the process noise of order one and products of
    SI covariances (1e-18 m^2 next to 1e17 N^2) far from float64's range limits. It does
    not make ``P`` well conditioned (with the paper's tuning the scaled ``P`` still spans
    some 20 decades); the Joseph form keeps ``P`` symmetric positive definite.

    Parameters
    ----------
    mass : float
        Slider mass ``m`` (kg), > 0.
    force_constant : float
        Force constant ``k_A`` (N/A), > 0.
    period : float
        Control period ``T`` (s), > 0.
    Q : array_like
        Process-noise covariance per step in SI: 4 variances or a 4x4 matrix.
    R : float
        Measurement variance (m^2), > 0.
    x0 : array_like, optional
        Initial state estimate (SI); zeros if omitted.
    P0 : array_like, optional
        Initial covariance (SI); ``Q`` if omitted.
    r_schedule : RSchedule, optional
        How ``R_k`` varies (:class:`ConstantR`, :class:`VelocityScaledR`,
        :class:`ReferenceScaledR`, :class:`CovarianceMatchingR`, :class:`SageHusaR`);
        constant if omitted.

    Attributes
    ----------
    F, B, H : numpy.ndarray
        Transition matrix, input vector and measurement row.
    kind : str
        ``"kalman"``, its name in the compensator registry.

    References
    ----------
    .. [1] A. Amthor, S. Zschaeck, C. Ament, "Position control on nanometer scale based on
       an adaptive friction compensation scheme", IECON 2008 (the founding paper).
    .. [2] R. G. Brown, P. Y. C. Hwang, "Introduction to Random Signals and Applied
       Kalman Filtering", 4th ed., Wiley, 2012 (Joseph form).

    Examples
    --------
    >>> import numpy as np
    >>> from nanostage.compensators import KalmanFrictionObserver
    >>> obs = KalmanFrictionObserver(10.0, 5.0, 1.6e-4, Q=[1e-16, 1e2, 1e17, 1e2], R=1e9)
    >>> bool(np.isclose(obs.B[0], 5.0 * 1.6e-4**2 / (2 * 10.0), rtol=1e-14, atol=0.0))
    True
    """

    code: ClassVar[int] = _kernels.KALMAN
    kind: ClassVar[str] = "kalman"

    mass: float
    force_constant: float
    period: float
    Q: np.ndarray
    R: float
    x0: np.ndarray | None = None
    P0: np.ndarray | None = None
    r_schedule: RSchedule | None = None
    F: np.ndarray = field(init=False, repr=False)
    B: np.ndarray = field(init=False, repr=False)
    H: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", check.positive("mass", self.mass, "kg"))
        set_(self, "force_constant", check.positive("force_constant", self.force_constant, "N/A"))
        set_(self, "period", check.positive("period", self.period, "s"))
        set_(self, "Q", as_covariance("Q", self.Q, 4))
        set_(self, "R", check.positive("R", self.R, "m^2"))
        # a copy: freezing the caller's array in place would be a side effect
        x0 = np.zeros(4) if self.x0 is None else check.array_1d("x0", self.x0).copy()
        if x0.size != 4:
            raise ValueError(f"x0 must hold 4 values [x, v, F, dF/dt], got {x0.size}")
        x0.setflags(write=False)
        set_(self, "x0", x0)
        set_(self, "P0", self.Q if self.P0 is None else as_covariance("P0", self.P0, 4))
        schedule = ConstantR() if self.r_schedule is None else self.r_schedule
        if not isinstance(schedule, SCHEDULES):
            names = ", ".join(c.__name__ for c in SCHEDULES)
            raise ValueError(f"r_schedule must be one of {names}, got {type(schedule).__name__}")
        set_(self, "r_schedule", schedule)
        F, B = discretize(self.mass, self.force_constant, self.period)
        for arr in (F, B):
            arr.setflags(write=False)
        set_(self, "F", F)
        set_(self, "B", B)
        H = np.array([1.0, 0.0, 0.0, 0.0])
        H.setflags(write=False)
        set_(self, "H", H)

    @classmethod
    def paper(cls, stage: Stage, *, adaptive: bool = False) -> KalmanFrictionObserver:
        """The founding paper's tuning for ``stage``, converted to SI.

        ``Q = diag(100, 1e20, 1e35, 1e20)`` and ``R = 1e27`` in nm, nm/s, nN, nN/s
        (variances), i.e. ``Q = diag(1e-16 m^2, 1e2 m^2/s^2, 1e17 N^2, 1e2 N^2/s^2)`` and
        ``R = 1e9 m^2`` in SI. Only the ratios matter for the gain; see
        :meth:`bandwidth_hz` for the resulting observer bandwidth.

        Parameters
        ----------
        stage : Stage
            Supplies the mass, force constant and control period.
        adaptive : bool
            Use :meth:`VelocityScaledR.paper` (R grows with the estimated velocity)
            instead of a constant R.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        return cls(
            mass=stage.mass,
            force_constant=stage.force_constant,
            period=1.0 / stage.control_rate,
            Q=np.array(PAPER_Q_NM) * NM2_TO_M2,
            R=PAPER_R_NM * NM2_TO_M2,
            r_schedule=VelocityScaledR.paper() if adaptive else ConstantR(),
        )

    @classmethod
    def for_stage(cls, stage: Stage) -> KalmanFrictionObserver:
        """The paper's tuning with a constant R for the nominal ``stage`` (:meth:`paper`).

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        KalmanFrictionObserver
            ``KalmanFrictionObserver.paper(stage)``.
        """
        return cls.paper(stage)

    @property
    def uses_reference(self) -> bool:  # type: ignore[override]
        """True for the reference-scaled R law (the loop then passes the reference speed)."""
        return isinstance(self.r_schedule, ReferenceScaledR)

    @classmethod
    def physical(cls, stage: Stage, r_schedule: RSchedule | None = None) -> KalmanFrictionObserver:
        """The paper's gain with ``R`` the nominal sensor's true variance.

        ``R = sigma_n^2 + q^2 / 12`` (white noise and quantisation of the nominal stage's
        interferometer; :data:`R_IDEAL_SENSOR` for an ideal one) and ``Q`` the paper's
        scaled by ``R / R_paper``: the Kalman gain and the bandwidth depend only on the
        ratios ``Q / R`` and equal :meth:`paper`'s at the start, but the innovations are
        now measured against a physical variance, so NIS and the innovation-based R laws
        mean something.

        Parameters
        ----------
        stage : Stage
            The nominal stage (mass, force constant, rate, sensor noise and resolution).
        r_schedule : RSchedule, optional
            The R law; constant if omitted.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        R = stage.sensor_noise**2 + stage.sensor_resolution**2 / 12.0
        R = R if R > 0 else R_IDEAL_SENSOR
        R_paper = PAPER_R_NM * NM2_TO_M2
        return cls(
            mass=stage.mass,
            force_constant=stage.force_constant,
            period=1.0 / stage.control_rate,
            Q=np.array(PAPER_Q_NM) * NM2_TO_M2 * (R / R_paper),
            R=R,
            r_schedule=r_schedule,
        )

    # -- scaled filter --------------------------------------------------------------
    @property
    def scale(self) -> np.ndarray:
        """State scaling ``d = sqrt(diag(Q))`` (1 where a variance is 0), SI units."""
        q = np.sqrt(np.diag(self.Q))
        return np.where(q > 0, q, 1.0)

    def packed(self) -> tuple[np.ndarray, ...]:
        """Scaled ``(F, B, Q, r, d)`` for the compiled step.

        Returns
        -------
        tuple of numpy.ndarray
            ``F_s = D^-1 F D``, ``B_s = D^-1 B``, ``Q_s = D^-1 Q D^-1``, the packed R
            schedule in scaled units and ``d``.
        """
        d = self.scale
        Fs = self.F * d[None, :] / d[:, None]
        Bs = self.B / d
        Qs = self.Q / np.outer(d, d)
        r = pack_schedule(self.r_schedule, self.R / d[0] ** 2)
        return (
            np.ascontiguousarray(Fs),
            np.ascontiguousarray(Bs),
            np.ascontiguousarray(Qs),
            r,
            d,
        )

    def pack(self, initial_position: float = 0.0) -> tuple[int, np.ndarray, np.ndarray]:
        """Kernel code, flat parameters and flat initial state for the closed loop.

        The layout is that of :func:`nanostage.compensators._kernels.kalman.kalman_step`:
        the scaled ``F, B, Q``, the scaling ``d``, the nominal ``k_A`` and the R schedule;
        the scaled ``x0`` (its position shifted by ``initial_position``), ``P0`` and the
        schedule's state.

        Parameters
        ----------
        initial_position : float
            Position (m) at the start of the run, added to ``x0[0]``.

        Returns
        -------
        code : int
            ``_kernels.KALMAN``.
        params, state : numpy.ndarray
            Contiguous float64 arrays.
        """
        Fs, Bs, Qs, r, d = self.packed()
        x0, P0 = self.init()
        x0[0] += check.finite("initial_position", initial_position, "m")
        params = np.concatenate((Fs.ravel(), Bs, Qs.ravel(), d, [self.force_constant], r))
        state = np.concatenate(
            (x0 / d, (P0 / np.outer(d, d)).ravel(), self.r_schedule.initial_state())
        )
        return self.code, params, state

    def init(self) -> tuple[np.ndarray, np.ndarray]:
        """Initial ``(x, P)`` in SI units.

        Returns
        -------
        x : numpy.ndarray
            Initial state estimate (4,).
        P : numpy.ndarray
            Initial covariance (4x4).
        """
        return np.array(self.x0), np.array(self.P0)

    def step(
        self, state: tuple[np.ndarray, np.ndarray], current: float, position: float
    ) -> tuple[tuple[np.ndarray, np.ndarray], float]:
        """One predict(``current``) + update(``position``), pure: returns the new state.

        Parameters
        ----------
        state : tuple of numpy.ndarray
            ``(x, P)`` in SI, as from :meth:`init` or a previous step.
        current : float
            Current applied over the previous period, ``u_{k-1}`` (A).
        position : float
            Position sample ``z_k`` (m).

        Returns
        -------
        state : tuple of numpy.ndarray
            The posterior ``(x, P)`` in SI.
        innovation : float
            ``z_k - H x-`` (m).
        """
        Fs, Bs, Qs, r, d = self.packed()
        x = np.asarray(state[0], dtype=np.float64) / d
        P = np.asarray(state[1], dtype=np.float64) / np.outer(d, d)
        tmp = np.empty((4, 4))
        y = _kk.kf_step(
            Fs,
            Bs,
            Qs,
            r,
            self.r_schedule.initial_state(),
            d,
            x,
            P,
            float(current),
            float(position) / d[0],
            tmp,
        )
        return (x * d, P * np.outer(d, d)), float(y * d[0])

    def run(
        self, current: np.ndarray, position: np.ndarray, *, return_innovation: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Filter a logged sequence offline; posterior estimates ``[x, v, F, dF/dt]``.

        Sample ``k`` is processed as predict(``current[k-1]``) then update(``position[k]``),
        with ``current[-1] = 0`` (at rest before the log). This is the compiled step the
        closed loop uses.

        Parameters
        ----------
        current : array_like
            Motor current per control period (A), 1-D.
        position : array_like
            Measured position per control period (m), same length.
        return_innovation : bool
            Also return the innovations ``z_k - H x-_k`` (m).

        Returns
        -------
        numpy.ndarray
            ``(N, 4)`` posterior estimates in SI; with ``return_innovation``, a tuple of
            that and the ``(N,)`` innovations.
        """
        u = check.array_1d("current", current)
        z = check.array_1d("position", position)
        if u.size != z.size:
            raise ValueError(f"position must have the length of current ({u.size}), got {z.size}")
        Fs, Bs, Qs, r, d = self.packed()
        x, P = self.init()
        x = x / d
        P = P / np.outer(d, d)
        u_prev = np.concatenate(([0.0], u[:-1]))
        out = np.empty((z.size, 4))
        innov = np.empty(z.size)
        _kk.run_filter(
            Fs, Bs, Qs, r, self.r_schedule.initial_state(), d, x, P, u_prev, z / d[0], out, innov
        )
        out *= d
        innov *= d[0]
        return (out, innov) if return_innovation else out

    # -- steady state -----------------------------------------------------------------
    def steady_state_gain(self, R: float | None = None, tol: float = 1e-12) -> np.ndarray:
        """Stationary Kalman gain for a constant ``R``, from the discrete algebraic Riccati
        equation.

        The stationary prior covariance ``P`` solves
        ``P = F P F' - F P H' (H P H' + R)^-1 H P F' + Q``; it is computed by the
        structure-preserving doubling algorithm [1]_ in scaled coordinates, then once more
        in coordinates scaled by the first solution's standard deviations. Doubling
        converges quadratically, also for the near-unit-circle mode of ``dF/dt`` that the
        plain Riccati recursion needs ~1e11 steps to settle with the paper's tuning
        (``Q_dF / Q_F = 1e-15``). A filter run of finite length therefore reaches this gain
        only in the well-observed states ``x, v, F`` (to ~1e-8 for the paper's tuning).

        Parameters
        ----------
        R : float, optional
            Measurement variance (m^2); the observer's ``R`` if omitted.
        tol : float
            Convergence threshold of the doubling: the largest change of ``P_ij`` relative
            to ``sqrt(P_ii P_jj)``.

        Returns
        -------
        numpy.ndarray
            Gain ``K = P H' / (H P H' + R)`` (4,) in SI (``x += K (z - x-)``).

        Raises
        ------
        ValueError
            If the Riccati equation has no stationary solution the doubling can reach
            (e.g. a ``Q`` that leaves a marginally stable mode unexcited and unobserved).

        References
        ----------
        .. [1] E. K.-W. Chu, H.-Y. Fan, W.-W. Lin, "A structure-preserving doubling
           algorithm for continuous-time algebraic Riccati equations", Linear Algebra
           Appl. 396, 55-80, 2005 (section 2, the discrete-time form).
        """
        Fs, _, Qs, _, d = self.packed()
        Rs = (self.R if R is None else check.positive("R", R, "m^2")) / d[0] ** 2
        tol = check.in_range("tol", tol, 0.0, 1e-3, low_open=True)
        P = stationary_prior(Fs, Qs, Rs, tol)
        # second pass in coordinates where the stationary P has a unit diagonal
        s = np.sqrt(np.diag(P))
        s = np.where(s > 0, s, 1.0)
        P = stationary_prior(Fs * s[None, :] / s[:, None], Qs / np.outer(s, s), Rs / s[0] ** 2, tol)
        P = P * np.outer(s, s)
        K = P[:, 0] / (P[0, 0] + Rs)
        return K * d / d[0]

    def observer_matrices(self) -> tuple[np.ndarray, ...]:
        """The stationary filter (constant R) as a linear observer, SI units.

        ``x_k = (I - K H) F x_{k-1} + (I - K H) B u_{k-1} + K y_k``, ``F_hat_k = e_F' x_k``
        with ``K`` from :meth:`steady_state_gain` (see
        :mod:`nanostage.compensators.bandwidth`).

        Returns
        -------
        tuple of numpy.ndarray
            ``(A, b_u, b_y, c)``.
        """
        K = self.steady_state_gain()
        IKH = np.eye(4) - np.outer(K, self.H)
        return IKH @ self.F, IKH @ self.B, K, np.array([0.0, 0.0, 1.0, 0.0])

    def disturbance_bandwidth_hz(self) -> float:
        """-3 dB frequency of the force disturbance to ``F_hat`` of the stationary filter
        (:func:`nanostage.compensators.bandwidth.bandwidth_hz`), the bandwidth every
        compensator is matched on.

        Returns
        -------
        float
            Bandwidth (Hz).
        """
        from .bandwidth import bandwidth_hz

        return bandwidth_hz(self.observer_matrices(), self.mass, self.period)

    def bandwidth_hz(self, R: float | None = None) -> float:
        """Observer bandwidth: the largest pole magnitude of the stationary filter, in Hz.

        The estimation error of the stationary filter evolves as
        ``e+ = (I - K H) F e``; its eigenvalues ``z`` map to ``s = ln(z) / T``, and the
        bandwidth is ``max |s| / (2 pi)``. For the paper's tuning the three poles of
        ``x, v, F`` lie on a circle (a third-order Butterworth pattern, the symmetric
        root locus of the triple integrator driven by the friction noise), so this is also
        their common radius, close to ``(Q_F / (m^2 R T^2))^(1/6) / (2 pi)``. A deadbeat pole
        (``z = 0``) gives ``inf``; values near or above the Nyquist rate ``1 / (2 T)``
        mean the filter follows the measurement within a sample or two.

        Parameters
        ----------
        R : float, optional
            Measurement variance (m^2); the observer's ``R`` if omitted.

        Returns
        -------
        float
            Bandwidth (Hz).
        """
        K = self.steady_state_gain(R)
        IKH = np.eye(4) - np.outer(K, self.H)
        z = np.linalg.eigvals(IKH @ self.F)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.log(z.astype(complex)) / self.period
        return float(np.max(np.abs(s)) / (2 * np.pi))


class AdaptiveKalmanObserver(KalmanFrictionObserver):
    """The paper's adaptive variant: R scaled with the estimated speed
    (:class:`VelocityScaledR`), ``kind = "kalman-adaptive"``.

    Parameters
    ----------
    mass, force_constant, period : float
        As :class:`KalmanFrictionObserver`.
    Q : array_like
        As :class:`KalmanFrictionObserver`.
    R : float
        As :class:`KalmanFrictionObserver`.
    x0, P0 : array_like, optional
        As :class:`KalmanFrictionObserver`.
    r_schedule : RSchedule, optional
        As :class:`KalmanFrictionObserver` (:meth:`for_stage` sets the kind's law).
    """

    kind: ClassVar[str] = "kalman-adaptive"

    @classmethod
    def for_stage(cls, stage: Stage) -> KalmanFrictionObserver:
        """:meth:`KalmanFrictionObserver.paper` with ``adaptive=True``.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        return cls.paper(stage, adaptive=True)


class ReferenceScaledKalmanObserver(KalmanFrictionObserver):
    """R scaled with the reference speed (:class:`ReferenceScaledR`), the paper's tuning
    otherwise; ``kind = "kalman-reference"``.

    Parameters
    ----------
    mass, force_constant, period : float
        As :class:`KalmanFrictionObserver`.
    Q : array_like
        As :class:`KalmanFrictionObserver`.
    R : float
        As :class:`KalmanFrictionObserver`.
    x0, P0 : array_like, optional
        As :class:`KalmanFrictionObserver`.
    r_schedule : RSchedule, optional
        As :class:`KalmanFrictionObserver` (:meth:`for_stage` sets the kind's law).
    """

    kind: ClassVar[str] = "kalman-reference"

    @classmethod
    def for_stage(cls, stage: Stage) -> KalmanFrictionObserver:
        """The paper's Q and R with :meth:`ReferenceScaledR.paper`.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        base = cls.paper(stage)
        return cls(
            base.mass,
            base.force_constant,
            base.period,
            Q=base.Q,
            R=base.R,
            r_schedule=ReferenceScaledR.paper(),
        )


class MehraKalmanObserver(KalmanFrictionObserver):
    """Innovation-based R by covariance matching (:class:`CovarianceMatchingR`) on the
    physical tuning (:meth:`KalmanFrictionObserver.physical`); ``kind = "kalman-mehra"``.

    Parameters
    ----------
    mass, force_constant, period : float
        As :class:`KalmanFrictionObserver`.
    Q : array_like
        As :class:`KalmanFrictionObserver`.
    R : float
        As :class:`KalmanFrictionObserver`.
    x0, P0 : array_like, optional
        As :class:`KalmanFrictionObserver`.
    r_schedule : RSchedule, optional
        As :class:`KalmanFrictionObserver` (:meth:`for_stage` sets the kind's law).
    """

    kind: ClassVar[str] = "kalman-mehra"

    @classmethod
    def for_stage(cls, stage: Stage) -> KalmanFrictionObserver:
        """:meth:`physical` with a 2000-innovation window.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        return cls.physical(stage, CovarianceMatchingR())


class SageHusaKalmanObserver(KalmanFrictionObserver):
    """Sage-Husa R with a forgetting factor (:class:`SageHusaR`) on the physical tuning;
    ``kind = "kalman-sage-husa"``.

    Parameters
    ----------
    mass, force_constant, period : float
        As :class:`KalmanFrictionObserver`.
    Q : array_like
        As :class:`KalmanFrictionObserver`.
    R : float
        As :class:`KalmanFrictionObserver`.
    x0, P0 : array_like, optional
        As :class:`KalmanFrictionObserver`.
    r_schedule : RSchedule, optional
        As :class:`KalmanFrictionObserver` (:meth:`for_stage` sets the kind's law).
    """

    kind: ClassVar[str] = "kalman-sage-husa"

    @classmethod
    def for_stage(cls, stage: Stage) -> KalmanFrictionObserver:
        """:meth:`physical` with ``b = 0.9995``.

        Parameters
        ----------
        stage : Stage
            The nominal model.

        Returns
        -------
        KalmanFrictionObserver
            The observer.
        """
        return cls.physical(stage, SageHusaR())
