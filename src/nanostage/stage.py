"""The plant the controller sees: slider, amplifier, interferometer and disturbances."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from . import _validate as check
from .friction import GMS, FrictionModel
from .friction import registry as friction_registry
from .io import atomic_write_text
from .io.tomlfile import read_toml
from .mode import FlexibleMode

# layout of Stage.pack(), read by the simulation kernel
(
    MASS,
    KA,
    I_MAX,
    I_LSB,
    RESOLUTION,
    SENSOR_NOISE,
    SENSOR_DT,
    RATIO,
    DELAY,
    SUBSTEPS,
    FORCE_NOISE,
    OFFSET,
    RIPPLE_AMP,
    RIPPLE_PERIOD,
    HAS_MODE,
    CMD_DELAY,
    HALL_PITCH,
) = range(17)
#: start of the mode's free ZOH table (4 x 4, row-major; rows x1 increment, v1, d, d';
#: columns v1, d, d', F; see FlexibleMode.zoh), then of its clamped table (2 x 2, rows
#: and columns d, d'); zeros for a rigid stage
ZOH = 17
ZOH_CLAMPED = ZOH + 16
N_PACKED = ZOH_CLAMPED + 4
#: allowed slider mass (kg) and force constant (N/A)
MASS_RANGE = (1e-6, 1e6)
FORCE_CONSTANT_RANGE = (1e-6, 1e6)
#: allowed command delay (control periods) and Hall electrical period (m)
COMMAND_DELAY_MAX = 100
HALL_PITCH_MAX = 10.0


@dataclass(frozen=True)
class Stage:
    """One axis of a positioning stage driven by current-controlled motors (SI units).

    Plant: ``m dv/dt = k_A h(x) (i + i_offset) + F_noise + F_ripple(x) - F_friction``,
    with ``i`` the command quantised by a ``dac_bits`` DAC over ``[-current_limit,
    current_limit]``, applied ``command_delay`` control periods after the controller
    computed it and held over the control period, ``F_ripple = A sin(2 pi x / p)`` the
    position-dependent force ripple of the motor, ``h(x)`` the six-step Hall commutation
    factor (1 when ``hall_pitch`` is 0) and ``F_noise`` white force noise held over each
    sensor sample. With a ``mode`` the slider is two bodies (:class:`FlexibleMode`): the
    motor and the friction act on body 1, the interferometer sees body 2. The
    interferometer samples the position at ``sensor_rate`` with white noise, quantised to
    ``sensor_resolution`` and delayed by ``measurement_delay`` samples; the controller
    reads the latest sample at ``control_rate``. Every value of :meth:`default` is
    explained in ``docs/stage.md``.

    Parameters
    ----------
    mass : float
        Slider mass (kg), in [1e-6, 1e6].
    force_constant : float
        Motor force constant ``k_A`` (N/A), in [1e-6, 1e6].
    friction : FrictionModel
        Friction of the guides (any model of :mod:`nanostage.friction`).
    current_limit : float
        Amplifier current limit (A), in (0, 1e4].
    dac_bits : int
        DAC resolution over ``[-current_limit, current_limit]``, 1 to 32 (0 = ideal).
    sensor_resolution : float
        Interferometer resolution (m), >= 0 (0 = no quantisation).
    sensor_noise : float
        Standard deviation of the white position noise (m), >= 0.
    sensor_rate : float
        Interferometer sample rate (Hz), > 0.
    control_rate : float
        Controller rate (Hz); ``sensor_rate / control_rate`` must be a whole number.
    measurement_delay : int
        Delay of the position samples (sensor samples), 0 to 1000.
    substeps : int
        Plant integration steps per sensor sample, 1 to 1000.
    force_noise : float
        Standard deviation of the white force disturbance, per sensor sample (N), >= 0.
    offset_current : float
        Amplifier offset current (A), ``|offset| < current_limit``.
    ripple_amplitude : float
        Amplitude of the position-dependent motor force ripple (N), >= 0.
    ripple_period : float
        Spatial period of the force ripple (m), > 0.
    mode : FlexibleMode or None
        The first structural mode (None: a rigid slider).
    command_delay : int
        Control periods between the controller's output and the amplifier, 0 to 100: the
        current computed at period ``k`` reaches the plant at ``k + command_delay``.
    hall_pitch : float
        Electrical period of a 3-phase motor commutated six-step on Hall sensors (m), in
        [0, 10]; 0 is ideal commutation. Otherwise the force factor is
        ``h = cos(theta_e - theta_hat)``, ``theta_e = 2 pi x1 / hall_pitch`` and
        ``theta_hat`` the centre of the 60-degree Hall sector holding ``theta_e``: it
        ripples between ``cos(30 deg)`` and 1 with period ``hall_pitch / 6``.

    Examples
    --------
    >>> from nanostage import Stage
    >>> stage = Stage.default()
    >>> round(stage.sensor_rate / stage.control_rate)
    4
    """

    mass: float
    force_constant: float
    friction: FrictionModel
    current_limit: float = 2.0
    dac_bits: int = 16
    sensor_resolution: float = 0.1e-9
    sensor_noise: float = 0.0
    sensor_rate: float = 25_000.0
    control_rate: float = 6_250.0
    measurement_delay: int = 0
    substeps: int = 1
    force_noise: float = 0.0
    offset_current: float = 0.0
    ripple_amplitude: float = 0.0
    ripple_period: float = 0.02
    mode: FlexibleMode | None = None
    command_delay: int = 0
    hall_pitch: float = 0.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        # physical ranges: a MEMS stage to a gantry; outside them the loop's numbers are
        # meaningless (a 1e-300 kg slider makes every gain and every error underflow)
        set_(self, "mass", check.in_range("mass", self.mass, MASS_RANGE[0], MASS_RANGE[1], "kg"))
        set_(
            self,
            "force_constant",
            check.in_range("force_constant", self.force_constant, *FORCE_CONSTANT_RANGE, "N/A"),
        )
        if not isinstance(self.friction, FrictionModel):
            raise ValueError(
                f"friction must be a nanostage.friction model, got {type(self.friction).__name__}"
            )
        set_(
            self,
            "current_limit",
            check.in_range("current_limit", self.current_limit, 0.0, 1e4, "A", low_open=True),
        )
        set_(self, "dac_bits", check.integer("dac_bits", self.dac_bits, 0, 32))
        set_(
            self,
            "sensor_resolution",
            check.in_range("sensor_resolution", self.sensor_resolution, 0.0, 1e-3, "m"),
        )
        set_(self, "sensor_noise", check.in_range("sensor_noise", self.sensor_noise, 0, 1e-3, "m"))
        set_(self, "sensor_rate", check.in_range("sensor_rate", self.sensor_rate, 1.0, 1e8, "Hz"))
        set_(
            self,
            "control_rate",
            check.in_range("control_rate", self.control_rate, 1.0, self.sensor_rate, "Hz"),
        )
        ratio = self.sensor_rate / self.control_rate
        if abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                "control_rate must divide sensor_rate by a whole number, got "
                f"{self.sensor_rate!r} / {self.control_rate!r} = {ratio:g}"
            )
        set_(
            self,
            "measurement_delay",
            check.integer("measurement_delay", self.measurement_delay, 0, 1000),
        )
        set_(self, "substeps", check.integer("substeps", self.substeps, 1, 1000))
        set_(self, "force_noise", check.nonnegative("force_noise", self.force_noise, "N"))
        offset = check.finite("offset_current", self.offset_current, "A")
        if abs(offset) >= self.current_limit:
            raise ValueError(
                f"offset_current must be in (-{self.current_limit:g}, {self.current_limit:g}) A, "
                f"got {self.offset_current!r}"
            )
        set_(self, "offset_current", offset)
        set_(
            self,
            "ripple_amplitude",
            check.nonnegative("ripple_amplitude", self.ripple_amplitude, "N"),
        )
        set_(self, "ripple_period", check.positive("ripple_period", self.ripple_period, "m"))
        if self.mode is not None and not isinstance(self.mode, FlexibleMode):
            raise ValueError(
                f"mode must be a nanostage.FlexibleMode or None, got {type(self.mode).__name__}"
            )
        set_(
            self,
            "command_delay",
            check.integer("command_delay", self.command_delay, 0, COMMAND_DELAY_MAX),
        )
        set_(
            self,
            "hall_pitch",
            check.in_range("hall_pitch", self.hall_pitch, 0.0, HALL_PITCH_MAX, "m"),
        )

    # -- derived -----------------------------------------------------------------------
    @property
    def control_period(self) -> float:
        """Controller period ``1 / control_rate`` (s)."""
        return 1.0 / self.control_rate

    @property
    def samples_per_control(self) -> int:
        """Sensor samples per control period (whole number)."""
        return round(self.sensor_rate / self.control_rate)

    @property
    def current_lsb(self) -> float:
        """DAC step ``2 current_limit / 2**dac_bits`` (A); 0 for an ideal DAC."""
        return 0.0 if self.dac_bits == 0 else 2.0 * self.current_limit / 2.0**self.dac_bits

    def pack(self) -> np.ndarray:
        """Parameters in the simulation kernel's layout (float64, SI).

        Returns
        -------
        numpy.ndarray
            See the index constants at the top of :mod:`nanostage.stage`.
        """
        p = np.empty(N_PACKED)
        p[MASS] = self.mass
        p[KA] = self.force_constant
        p[I_MAX] = self.current_limit
        p[I_LSB] = self.current_lsb
        p[RESOLUTION] = self.sensor_resolution
        p[SENSOR_NOISE] = self.sensor_noise
        p[SENSOR_DT] = 1.0 / self.sensor_rate
        p[RATIO] = self.samples_per_control
        p[DELAY] = self.measurement_delay
        p[SUBSTEPS] = self.substeps
        p[FORCE_NOISE] = self.force_noise
        p[OFFSET] = self.offset_current
        p[RIPPLE_AMP] = self.ripple_amplitude
        p[RIPPLE_PERIOD] = self.ripple_period
        p[HAS_MODE] = 0.0 if self.mode is None else 1.0
        p[CMD_DELAY] = self.command_delay
        p[HALL_PITCH] = self.hall_pitch
        p[ZOH:] = 0.0
        if self.mode is not None:
            free, clamped = self.mode.zoh(self.mass, 1.0 / (self.sensor_rate * self.substeps))
            p[ZOH:ZOH_CLAMPED] = free.ravel()
            p[ZOH_CLAMPED:N_PACKED] = clamped.ravel()
        return p

    def force_to_position(self) -> tuple[np.ndarray, np.ndarray]:
        """Continuous transfer function from motor force to the sensed position.

        ``1 / (m s^2)`` for a rigid slider; with a mode, ``X2 / F`` of
        :meth:`FlexibleMode.transfer_function`. Friction, delays, sampling and the Hall
        factor are left out.

        Returns
        -------
        tuple of numpy.ndarray
            Numerator and denominator coefficients, highest power first.
        """
        if self.mode is None:
            return np.array([1.0]), np.array([self.mass, 0.0, 0.0])
        return self.mode.transfer_function(self.mass)

    def replace(self, **changes: Any) -> Stage:
        """A copy with ``changes`` applied (validated again).

        Parameters
        ----------
        **changes
            Field names and new values.

        Returns
        -------
        Stage
            The new stage.
        """
        names = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - names)
        if unknown:
            raise ValueError(f"unknown Stage field(s): {', '.join(unknown)}")
        return dataclasses.replace(self, **changes)

    # -- the default stage ---------------------------------------------------------------
    @classmethod
    def default(cls) -> Stage:
        """The outer axis of the founding paper's 200 mm stage, as reconstructed.

        A 10 kg slider on ball-bearing guides (GMS friction: Coulomb 0.2 N, static
        0.25 N, gross rolling after 2 µm of pre-rolling), motors with 10 N/A in
        total, a 16-bit current DAC over +-2 A, an interferometer with 0.1 nm resolution
        and 0.3 nm noise at 25 kHz, and a controller at 6.25 kHz with one sample of
        transport delay. Sources and assumptions: ``docs/stage.md``.

        Returns
        -------
        Stage
            The default stage.
        """
        friction = GMS.from_presliding(
            coulomb_force=0.2,
            static_force=0.25,
            presliding_distance=2e-6,
            n_elements=16,
            stribeck_velocity=1e-4,
            viscous_coefficient=2.0,
            attraction=2e3,
        )
        return cls(
            mass=10.0,
            force_constant=10.0,
            friction=friction,
            current_limit=2.0,
            dac_bits=16,
            sensor_resolution=0.1e-9,
            sensor_noise=0.3e-9,
            sensor_rate=25_000.0,
            control_rate=6_250.0,
            measurement_delay=1,
            substeps=1,
            force_noise=1e-3,
            offset_current=0.0,
            ripple_amplitude=0.0,
            ripple_period=0.02,
        )

    # -- TOML ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """All fields as plain values, the friction model as a nested table.

        Returns
        -------
        dict
            Suitable for :meth:`from_dict` and TOML.
        """
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "friction":
                out[f.name] = friction_registry.to_dict(value)
            elif f.name == "mode":
                # TOML has no null: a rigid stage has no [mode] table
                if value is not None:
                    out[f.name] = value.to_dict()
            else:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "stage") -> Stage:
        """Build a stage from :meth:`to_dict`'s form, refusing unknown keys.

        Parameters
        ----------
        data : dict
            Stage fields; ``friction`` a table with a ``model`` key, ``mode`` (optional)
            a table of :class:`FlexibleMode` fields. Missing fields take the defaults of
            :meth:`default`; no ``mode`` means a rigid slider.
        source : str
            Where the data came from, for error messages.

        Returns
        -------
        Stage
            The validated stage.
        """
        if not isinstance(data, dict):
            raise ValueError(f"{source}: expected a table, got {type(data).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ValueError(
                f"{source}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(names)})"
            )
        base = cls.default().to_dict()
        merged = {**base, **data}
        try:
            friction = friction_registry.from_dict(merged.pop("friction"))
            mode = merged.pop("mode", None)
            if mode is not None:
                mode = FlexibleMode.from_dict(mode)
            return cls(friction=friction, mode=mode, **merged)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def from_toml(cls, path: str | Path) -> Stage:
        """Load a stage from a TOML file (see :meth:`to_toml` for the layout).

        Parameters
        ----------
        path : str or pathlib.Path
            The file.

        Returns
        -------
        Stage
            The validated stage.
        """
        return cls.from_dict(read_toml(path), source=str(path))

    def to_toml(self, path: str | Path | None = None) -> str:
        """The stage as TOML text; written atomically to ``path`` if given.

        Parameters
        ----------
        path : str or pathlib.Path, optional
            Destination file.

        Returns
        -------
        str
            The TOML text (SI units; the friction model in a ``[friction]`` table, the
            mode, if any, in a ``[mode]`` table).
        """
        header = "# nanostage stage, SI units (kg, N/A, A, m, Hz, N); see docs/stage.md\n"
        text = header + tomli_w.dumps(self.to_dict())
        if path is not None:
            atomic_write_text(path, text)
        return text
