"""The generalized Maxwell-slip (GMS) friction model."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import _validate as check
from . import _kernels
from ._base import FrictionModel
from ._curve import StribeckSliding, check_stribeck

FRACTION_TOLERANCE = 1e-9  # |sum(alpha_i) - 1| allowed, rounding of user-computed fractions


def _elements(name: str, value: object, unit: str, *, positive: bool) -> tuple[float, ...]:
    """A per-element parameter as a tuple of floats, each checked (index in the message)."""
    arr = check.array_1d(name, value)
    test = check.positive if positive else check.nonnegative
    return tuple(test(f"{name}[{i}]", x, unit) for i, x in enumerate(arr.tolist()))


def _check_attraction(value: object) -> float:
    """``C > 0`` N/s; ``math.inf`` allowed (slipping elements follow ``alpha_i s(v)``)."""
    if isinstance(value, bool):
        raise ValueError(f"attraction must be a number > 0 N/s (inf allowed), got {value!r}")
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(
            f"attraction must be a number > 0 N/s (inf allowed), got {value!r}"
        ) from None
    if math.isnan(x) or x <= 0.0:
        raise ValueError(f"attraction must be > 0 N/s (inf allowed), got {value!r}")
    return x


def _design_curve(x: np.ndarray, Fs: float, delta: float, n: float) -> np.ndarray:
    """Virgin curve ``Fs [1 - (1 - x/delta)**n]`` of :meth:`GMS.from_presliding` (N)."""
    u = np.clip(x / delta, 0.0, 1.0)
    return Fs * (1.0 - (1.0 - u) ** n)


@dataclass(frozen=True)
class GMS(StribeckSliding, FrictionModel):
    """Generalized Maxwell-slip friction: ``N`` parallel elasto-slip elements.

    Element ``i`` is a spring of stiffness ``k_i`` (deflection ``z_i``) whose force can
    reach the share ``alpha_i`` of the Stribeck curve
    ``s(v) = Fc + (Fs - Fc) exp(-|v/vs|**delta)`` [1]_, [2]_:

    - sticking: ``dz_i/dt = v`` until ``k_i z_i`` reaches ``alpha_i s(v)`` on the side
      the motion drives it (``sgn(v) k_i z_i >= alpha_i |s(v)|``); the element then
      slips. A force above ``alpha_i |s(v)|`` on the other side (``s`` fell after a
      reversal) is being unloaded and the element keeps sticking;
    - slipping: ``dF_i/dt = C (alpha_i sgn(v) - F_i / s(v))``, ``F_i = k_i z_i``
      (the paper's ``sgn(v) C (alpha_i - F_i / s(v))`` with ``s`` signed with ``v``),
      frozen at ``v = 0``, until the velocity reverses; then it sticks again;
    - ``F = sum_i (k_i z_i + d_i dz_i/dt) + sigma2 v``.

    With ``s`` constant (``Fs = Fc``, or ``|v| << vs``) this is the Maxwell-slip (Iwan)
    model: rate-independent hysteresis that obeys Masing's rule and has non-local
    memory (inner loops are wiped out when they close) [2]_, [3]_. The attraction ``C``
    sets the frictional lag in sliding; ``C = inf`` makes slipping elements follow
    ``alpha_i s(v)`` without lag. In steady sliding ``F = sgn(v) s(v) + sigma2 v``.
    The kernel solves each element exactly with the velocity held over a step, so it is
    stable for any step and stiffness, and ``|k_i z_i| <= alpha_i Fs`` always.

    Symbols of the kernel: ``k_i`` stiffnesses, ``alpha_i`` fractions, ``Fc``
    coulomb_force, ``Fs`` static_force, ``vs`` stribeck_velocity, ``delta``
    stribeck_exponent, ``C`` attraction, ``d_i`` damping, ``sigma2``
    viscous_coefficient.

    Parameters
    ----------
    stiffnesses : sequence of float
        ``k_i`` (N/m), each > 0, at least one element.
    fractions : sequence of float
        ``alpha_i``, each > 0, summing to 1 (within 1e-9), same length.
    coulomb_force : float
        ``Fc`` (N), > 0.
    static_force : float
        ``Fs`` (N), >= ``coulomb_force``.
    stribeck_velocity : float
        ``vs`` (m/s), > 0.
    stribeck_exponent : float
        ``delta``, in (0, 10].
    attraction : float
        ``C`` (N/s), > 0; ``math.inf`` (default) for slipping without lag.
    damping : sequence of float, optional
        ``d_i`` (N s/m), each >= 0, same length; zeros if omitted.
    viscous_coefficient : float
        ``sigma2`` (N s/m), >= 0.

    References
    ----------
    .. [1] V. Lampaert, F. Al-Bender, J. Swevers, "A generalized Maxwell-slip friction
       model appropriate for control purposes", Proc. IEEE Int. Conf. Physics and
       Control (PhysCon), St. Petersburg, 2003.
    .. [2] F. Al-Bender, V. Lampaert, J. Swevers, "The generalized Maxwell-slip model: a
       novel model for friction simulation and compensation", IEEE Trans. Autom.
       Control 50(11), 1883-1887, 2005.
    .. [3] W. D. Iwan, "A distributed-element model for hysteresis and its steady-state
       dynamic response", ASME J. Appl. Mech. 33, 893-900, 1966; G. Masing,
       "Eigenspannungen und Verfestigung beim Messing", Proc. 2nd Int. Congress of
       Applied Mechanics, Zürich, 1926.

    Examples
    --------
    >>> from nanostage.friction import GMS
    >>> model = GMS((2e5, 1e5), (0.5, 0.5), coulomb_force=1.0, static_force=1.5,
    ...             stribeck_velocity=1e-3)
    >>> model.n_states
    6
    >>> round(float(model.steady_state(1e-3)), 4)
    1.1839
    """

    stiffnesses: tuple[float, ...]
    fractions: tuple[float, ...]
    coulomb_force: float
    static_force: float
    stribeck_velocity: float
    stribeck_exponent: float = 2.0
    attraction: float = math.inf
    damping: tuple[float, ...] | None = None
    viscous_coefficient: float = 0.0

    code: ClassVar[int] = _kernels.GMS

    def __post_init__(self) -> None:
        k = _elements("stiffnesses", self.stiffnesses, "N/m", positive=True)
        alpha = _elements("fractions", self.fractions, "", positive=True)
        if len(alpha) != len(k):
            raise ValueError(
                f"fractions must have one entry per element (len(stiffnesses) = {len(k)}), "
                f"got {len(alpha)}"
            )
        total = math.fsum(alpha)
        if abs(total - 1.0) > FRACTION_TOLERANCE:
            raise ValueError(
                f"fractions must sum to 1 (within {FRACTION_TOLERANCE:g}), got sum {total!r}"
            )
        if self.damping is None:
            d = (0.0,) * len(k)
        else:
            d = _elements("damping", self.damping, "N s/m", positive=False)
            if len(d) != len(k):
                raise ValueError(
                    f"damping must have one entry per element (len(stiffnesses) = {len(k)}), "
                    f"got {len(d)}"
                )
        check_stribeck(self)
        attraction = _check_attraction(self.attraction)
        object.__setattr__(
            self,
            "viscous_coefficient",
            check.nonnegative("viscous_coefficient", self.viscous_coefficient, "N s/m"),
        )
        # frozen: store the per-element fields as tuples of floats (hashable, immutable)
        object.__setattr__(self, "stiffnesses", k)
        object.__setattr__(self, "fractions", alpha)
        object.__setattr__(self, "damping", d)
        object.__setattr__(self, "attraction", attraction)

    @classmethod
    def from_presliding(
        cls,
        coulomb_force: float,
        static_force: float,
        presliding_distance: float,
        *,
        n_elements: int = 10,
        stribeck_velocity: float,
        stribeck_exponent: float = 2.0,
        attraction: float = math.inf,
        damping: float = 0.0,
        viscous_coefficient: float = 0.0,
        presliding_exponent: float = 2.0,
    ) -> GMS:
        """GMS whose virgin (initial loading) curve follows pre-sliding data.

        Design curve (at ``|v| << vs``, where ``s = Fs``):
        ``F(x) = Fs [1 - (1 - x/delta)**n]`` for ``0 <= x <= delta``, ``Fs`` beyond,
        with ``delta`` the pre-sliding distance at which gross sliding sets in and
        initial stiffness ``n Fs / delta``. ``n = 2`` (default) is the parabola
        ``Fs (2 x/delta - (x/delta)**2)``, which is also Dahl's curve
        ``dF/dx = sigma (1 - F/Fs)**i`` for ``i = 1/2``, ``sigma = 2 Fs/delta`` [2]_;
        ``n = 3/2`` is the Cattaneo-Mindlin curve of an elastic sphere on a flat under
        constant normal load, whose unloading obeys Masing's rule exactly, the
        contact of a ball in a guideway [3]_, [4]_.

        Realisation: the Maxwell-slip virgin curve ``sum_i min(k_i x, alpha_i Fs)`` is
        piecewise linear with slope ``F'(x) = sum of k_i over elements with
        break-away displacement Delta_i > x``. It is made the envelope of the tangents
        of the design curve at ``x_j = j delta / N``, ``j = 0..N``: element ``i`` takes
        the stiffness the curve loses between ``x_(i-1)`` and ``x_i``,
        ``k_i = F'(x_(i-1)) - F'(x_i)``, and breaks away where those two tangents meet,
        ``Delta_i``; ``alpha_i = k_i Delta_i / Fs``. The result touches the design curve
        at every ``x_j``, has its initial stiffness ``F'(0)`` and reaches ``Fs`` at
        ``x_N = delta`` exactly, so ``sum alpha_i = 1``; it lies above the curve in
        between. For the parabola ``k_i = 2 Fs / (N delta)``, ``Delta_i = (i - 1/2)
        delta / N`` and the largest excess is ``Fs / (4 N**2)``, at the break points
        (placing the break points at ``i delta / N`` instead costs ``O(Fs / N)``).

        Parameters
        ----------
        coulomb_force : float
            ``Fc`` (N), > 0.
        static_force : float
            ``Fs`` (N), >= ``coulomb_force``: the force at the end of pre-sliding.
        presliding_distance : float
            ``delta`` (m), > 0.
        n_elements : int
            ``N`` >= 1.
        stribeck_velocity : float
            ``vs`` (m/s), > 0.
        stribeck_exponent : float
            Exponent of the Stribeck curve, in (0, 10].
        attraction : float
            ``C`` (N/s), > 0 or ``math.inf``.
        damping : float
            Total element damping ``sum d_i`` (N s/m), >= 0, shared in proportion to
            the stiffnesses (one time constant ``d_i / k_i`` for all elements).
        viscous_coefficient : float
            ``sigma2`` (N s/m), >= 0.
        presliding_exponent : float
            ``n`` of the design curve, in (1, 10]; 2 parabola, 1.5 Cattaneo-Mindlin.

        Returns
        -------
        GMS
            The model, elements ordered by break-away displacement.

        References
        ----------
        .. [1] F. Al-Bender, W. Symens, "Characterization of frictional hysteresis in
           ball-bearing guideways", Wear 258, 2005.
        .. [2] P. R. Dahl, "Solid friction damping of mechanical vibrations", AIAA J.
           14(12), 1675-1682, 1976.
        .. [3] R. D. Mindlin, H. Deresiewicz, "Elastic spheres in contact under varying
           oblique forces", ASME J. Appl. Mech. 20, 327-344, 1953.
        .. [4] K. L. Johnson, Contact Mechanics, Cambridge University Press, 1985, ch. 7.

        Examples
        --------
        >>> from nanostage.friction import GMS
        >>> m = GMS.from_presliding(1.0, 1.5, 2e-6, n_elements=4, stribeck_velocity=1e-3)
        >>> round(sum(m.stiffnesses))  # initial stiffness 2 Fs / delta
        1500000
        >>> round(sum(m.fractions), 12)
        1.0
        """
        fs = check.finite("static_force", static_force, "N")
        delta = check.positive("presliding_distance", presliding_distance, "m")
        n = check.integer("n_elements", n_elements, 1)
        expo = check.in_range("presliding_exponent", presliding_exponent, 1.0, 10.0, low_open=True)
        total_damping = check.nonnegative("damping", damping, "N s/m")
        if fs <= 0.0:
            raise ValueError(f"static_force must be > 0 N, got {static_force!r}")
        x = delta * np.arange(n + 1) / n
        f = _design_curve(x, fs, delta, expo)
        # F'(x) = n Fs / delta (1 - x/delta)**(n - 1), zero at x = delta
        slope = expo * fs / delta * (1.0 - x / delta) ** (expo - 1.0)
        slope[-1] = 0.0
        k = slope[:-1] - slope[1:]
        # tangents at a = x_(i-1) and b = x_i meet where F(a) + F'(a)(x - a) = F(b) + F'(b)(x - b)
        a, b = x[:-1], x[1:]
        breakaway = (f[1:] - f[:-1] + a * slope[:-1] - b * slope[1:]) / k
        alpha = k * breakaway / fs
        # rounding only: sum(alpha) = 1 exactly in exact arithmetic
        alpha = alpha / math.fsum(alpha)
        return cls(
            stiffnesses=tuple(k.tolist()),
            fractions=tuple(alpha.tolist()),
            coulomb_force=coulomb_force,
            static_force=fs,
            stribeck_velocity=stribeck_velocity,
            stribeck_exponent=stribeck_exponent,
            attraction=attraction,
            damping=tuple((total_damping * k / k.sum()).tolist()),
            viscous_coefficient=viscous_coefficient,
        )

    @property
    def n_elements(self) -> int:
        """Number of Maxwell-slip elements ``N``."""
        return len(self.stiffnesses)

    @property
    def n_states(self) -> int:
        """``2 N`` states: deflections ``z_i`` (m), then modes (0 stick, +-1 slip)."""
        return 3 * self.n_elements

    def pack(self) -> np.ndarray:
        """``[N, Fc, Fs, vs, delta, C, sigma2, k_1..k_N, alpha_1..alpha_N, d_1..d_N,
        alpha_1/k_1..alpha_N/k_N]``."""
        header = [
            float(self.n_elements),
            self.coulomb_force,
            self.static_force,
            self.stribeck_velocity,
            self.stribeck_exponent,
            self.attraction,
            self.viscous_coefficient,
        ]
        ratio = [a / k for a, k in zip(self.fractions, self.stiffnesses, strict=True)]
        return np.array(
            header + list(self.stiffnesses) + list(self.fractions) + list(self.damping) + ratio
        )

    def virgin_curve(self, displacement: np.ndarray | float) -> np.ndarray:
        """Initial loading curve from rest at ``|v| << vs``: ``sum_i min(k_i x, alpha_i Fs)``.

        Parameters
        ----------
        displacement : array_like
            Displacement ``x`` from the relaxed state (m); odd in ``x``.

        Returns
        -------
        numpy.ndarray
            Friction force (N), same shape as ``displacement``.
        """
        x = np.asarray(displacement, dtype=np.float64)
        k = np.asarray(self.stiffnesses)
        cap = np.asarray(self.fractions) * self.static_force
        ax = np.abs(x)[..., None]
        return np.sign(x) * np.minimum(k * ax, cap).sum(axis=-1)
