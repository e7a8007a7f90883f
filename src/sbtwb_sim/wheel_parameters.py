"""The wheels, tyres and floor contact of the wheels model: parameters with their sources.

A pure-data module (no MuJoCo): :mod:`sbtwb_sim.sim.config` holds them as the ``[wheels]`` table
of a scenario, :mod:`sbtwb_sim.physics.wheels` builds the model from them.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from .errors import InputError

__all__ = ["OPERATING", "WheelParameters"]

OPERATING = ("forward_speed_m_s", "drive_gain_n_m_s")
"""Fields of :class:`WheelParameters` that set up a run, not the model."""

# The hinge model's drawing (sbtwb_sim.physics.parts.GEOMETRY), repeated here without the import
# (parts imports the configuration, which imports this module); a test checks they agree.
_LENGTH_M = 1.19
_WHEEL_RADIUS_M = 0.2


@dataclass(frozen=True)
class WheelParameters:
    """The wheels, tyres and floor contact: what the hinge model leaves out.

    Every default is either taken from a source or an assumption, as stated.

    Attributes
    ----------
    wheel_radius_m : float
        Rolling radius [m]. 0.2 m: the hinge model's drawing (``GEOMETRY``); the paper gives only
        the overall size 1.19 x 0.5 x 0.4 m (Section II), so this is an assumption (16-inch wheels).
    wheelbase_m : float
        Distance between the axles [m]. 0.79 m = 1.19 m overall length (Section II) less one
        wheel diameter, as the hinge model draws it.
    crown_radius_m : float
        Radius of the tyre's cross-section at the tread [m]. 0.02 m: assumption, half the width of
        a 40 mm tyre (a tyre's cross-section is roughly round).
    friction : float
        Tyre-floor sliding friction coefficient [-]. 0.8: assumption, rubber on dry concrete
        (typically 0.6-0.9).
    wheel_mass_kg : float
        Mass of one wheel with its tyre [kg], part of Table I's m1. 1.0 kg: assumption.
    wheel_spin_inertia_kg_m2 : float
        One wheel's moment of inertia about its axle [kg m^2]. 0.028 = 0.7 m r^2: assumption, the
        ratio I / (m r^2) of the benchmark bicycle's wheels (0.67 and 0.76, Meijaard et al. 2007,
        Proc. R. Soc. A 463:1955) for a rim-heavy wheel.
    wheel_diametral_inertia_kg_m2 : float
        One wheel's moment about a diameter [kg m^2], part of Table I's I1. 0.014: half the spin
        moment (a thin wheel; the benchmark's 0.0603 / 0.12).
    contact_timeconst_s : float
        MuJoCo ``solref`` time constant of the tyre-floor contact [s]. 0.005 s: assumption, as stiff
        as MuJoCo recommends for the default 0.5 ms step (``timeconst >= 2 timestep``, MuJoCo's
        "solref" documentation); MuJoCo's default 0.02 s would let the tyres sink visibly.
    contact_dampratio : float
        ``solref`` damping ratio [-]. 1: critical damping, MuJoCo's default.
    contact_impedance : float
        ``solimp`` d0 = d_width [-] (constant impedance). 0.99: assumption; the constraint force
        removes this fraction of an unconstrained acceleration (MuJoCo's default 0.9-0.95 lets
        10 % of it through: a visible slow sideways creep of a tyre that should grip).
    forward_speed_m_s : float
        Rolling speed [m/s] at the start of a run, held by the rear wheel's speed servo (an
        operating condition, not part of the MJCF). 0: standing still, the rear wheel free.
    drive_gain_n_m_s : float
        Gain of the rear wheel's speed servo [N m per rad/s] when ``forward_speed_m_s`` is not 0.
        5: assumption, a drive that corrects a speed error in about 0.1 s (the bicycle's inertia
        about the rear contact, ~M r^2 = 0.56 kg m^2, over the gain).
    """

    wheel_radius_m: float = _WHEEL_RADIUS_M
    wheelbase_m: float = _LENGTH_M - 2 * _WHEEL_RADIUS_M
    crown_radius_m: float = 0.02
    friction: float = 0.8
    wheel_mass_kg: float = 1.0
    wheel_spin_inertia_kg_m2: float = 0.028
    wheel_diametral_inertia_kg_m2: float = 0.014
    contact_timeconst_s: float = 0.005
    contact_dampratio: float = 1.0
    contact_impedance: float = 0.99
    forward_speed_m_s: float = 0.0
    drive_gain_n_m_s: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError("must be a number", key=f"wheels.{f.name}", value=value)
            if f.name == "forward_speed_m_s":
                if not math.isfinite(value):
                    raise InputError("must be finite", key=f"wheels.{f.name}", value=value)
            elif not math.isfinite(value) or value <= 0.0:
                raise InputError("must be finite and positive", key=f"wheels.{f.name}", value=value)
        if self.crown_radius_m >= self.wheel_radius_m:
            raise InputError(
                "must be below wheel_radius_m (the tyre's cross-section is inside the wheel)",
                key="wheels.crown_radius_m",
                value=self.crown_radius_m,
            )
        if self.contact_impedance >= 1.0:
            raise InputError(
                "must be below 1", key="wheels.contact_impedance", value=self.contact_impedance
            )

    def to_dict(self) -> dict[str, float]:
        """The parameters as a plain ``{name: value}`` mapping (SI units)."""
        return {k: float(v) for k, v in asdict(self).items()}

    def model_dict(self) -> dict[str, float]:
        """The parameters the MJCF is made of (:data:`OPERATING` left out)."""
        return {k: v for k, v in self.to_dict().items() if k not in OPERATING}
