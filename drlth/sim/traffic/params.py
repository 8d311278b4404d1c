"""Typed, frozen parameters of vehicles and cyclists (loadable with ``load_dataclass``).

The kernels take the parameters as a float64 vector; ``as_array()`` packs them
in the order of the ``V_*`` / ``C_*`` indices below.

IDM gap convention: the gap is *net* (bumper to bumper, along the path).
highway-env's ``DISTANCE_WANTED = 5 m + LENGTH`` is measured centre to centre
between two cars of length ``LENGTH``, which is exactly a 5 m net gap; the net
form extends that rule to obstacles of any size (a pedestrian, the robot).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from drlth.errors import ConfigError

# vehicle parameter vector indices
(
    V_ACCEL,
    V_DECEL,
    V_MIN_GAP,
    V_HEADWAY,
    V_DELTA,
    V_LOOKAHEAD,
    V_SAMPLE_STEP,
    V_WHEELBASE_RATIO,
    V_MAX_STEER,
    V_PURSUIT_GAIN,
    V_PURSUIT_MIN,
    V_MAX_BRAKE,
    V_CORRIDOR_MARGIN,
    V_HARD_MARGIN,
) = range(14)

# cyclist parameter vector indices
(
    C_ACCEL,
    C_DECEL,
    C_MIN_GAP,
    C_HEADWAY,
    C_DELTA,
    C_LOOKAHEAD,
    C_SAMPLE_STEP,
    C_EDGE_MARGIN,
    C_MAX_SHIFT,
    C_LATERAL_RATE,
    C_AVOID_DISTANCE,
    C_MAX_BRAKE,
    C_CORRIDOR_MARGIN,
    C_HARD_MARGIN,
) = range(14)


def _check_positive(obj: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(obj, name)
        if not np.isfinite(value) or value <= 0.0:
            raise ConfigError(f"{type(obj).__name__}.{name} must be > 0, got {value}")


@dataclass(frozen=True)
class VehicleParams:
    """Vehicles: kinematic bicycle + pure pursuit on the lane centre, IDM speed control."""

    accel: float = 3.0
    """IDM comfort acceleration a [m/s^2] (highway-env)."""
    decel: float = 5.0
    """IDM comfort deceleration b [m/s^2] (highway-env)."""
    min_gap: float = 5.0
    """IDM jam distance s0, net bumper-to-bumper [m] (= highway-env's 5 m + length c-to-c)."""
    headway: float = 1.5
    """IDM time headway T [s]."""
    delta: float = 4.0
    """IDM acceleration exponent."""
    lookahead: float = 40.0
    """How far ahead along its path a vehicle looks for obstacles [m]."""
    sample_step: float = 2.0
    """Spacing of the look-ahead path samples [m]."""
    wheelbase_ratio: float = 0.6
    """Wheelbase as a share of the vehicle length (axles symmetric about the centre)."""
    max_steer: float = 0.6
    """Steering limit [rad]."""
    pursuit_gain: float = 0.6
    """Pure-pursuit look-ahead per unit speed [s]."""
    pursuit_min: float = 4.0
    """Minimum pure-pursuit look-ahead from the rear axle [m]."""
    max_brake: float = 9.0
    """Physical braking limit [m/s^2] (IDM may ask more in an emergency)."""
    corridor_margin: float = 0.15
    """Extra lateral clearance: an obstacle closer than half-widths + this blocks [m]."""
    hard_margin: float = 0.3
    """Emergency stop: a step never closes the gap to an obstacle below this [m]."""
    length: float = 4.5
    """Default vehicle length at spawn [m]."""
    width: float = 1.9
    """Default vehicle width at spawn [m]."""
    vdes_min: float = 5.0
    """Desired speeds are drawn uniformly in [vdes_min, vdes_max] [m/s]."""
    vdes_max: float = 9.0
    """Upper bound of desired speeds [m/s]."""

    def __post_init__(self) -> None:
        _check_positive(
            self,
            tuple(f.name for f in fields(self) if f.name not in ("hard_margin", "corridor_margin")),
        )
        if self.hard_margin < 0 or self.corridor_margin < 0:
            raise ConfigError("VehicleParams margins must be >= 0")
        if self.vdes_min > self.vdes_max:
            raise ConfigError("VehicleParams.vdes_min must be <= vdes_max")
        if self.wheelbase_ratio >= 1.0:
            raise ConfigError("VehicleParams.wheelbase_ratio must be < 1")

    def as_array(self) -> np.ndarray:
        """The kernel's float64 parameter vector (indices ``V_*``)."""
        return np.array(
            [
                self.accel,
                self.decel,
                self.min_gap,
                self.headway,
                self.delta,
                self.lookahead,
                self.sample_step,
                self.wheelbase_ratio,
                self.max_steer,
                self.pursuit_gain,
                self.pursuit_min,
                self.max_brake,
                self.corridor_margin,
                self.hard_margin,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class CyclistParams:
    """Cyclists: lane following near the right edge, IDM-like slowing, bounded side-step."""

    speed_min: float = 3.0
    """Desired speeds are drawn uniformly in [speed_min, speed_max] [m/s] (DESIGN.md)."""
    speed_max: float = 6.0
    """Upper bound of desired speeds [m/s]."""
    radius: float = 0.4
    """Disc radius of a cyclist for collisions and sensors [m]."""
    accel: float = 1.0
    """IDM acceleration [m/s^2]."""
    decel: float = 2.0
    """IDM comfort deceleration [m/s^2]."""
    min_gap: float = 1.5
    """IDM jam distance, net [m]."""
    headway: float = 1.5
    """IDM time headway [s]; with a = 1 it damps the approach to a stop (overshoot < 2 cm)."""
    delta: float = 4.0
    """IDM exponent."""
    lookahead: float = 15.0
    """Obstacle look-ahead along the lane [m]."""
    sample_step: float = 1.5
    """Spacing of the look-ahead samples [m]."""
    edge_margin: float = 0.8
    """Distance of the riding line from the right lane edge [m]."""
    max_shift: float = 0.8
    """Largest lateral side-step away from the riding line [m]."""
    lateral_rate: float = 0.6
    """Largest lateral speed while side-stepping [m/s]."""
    avoid_distance: float = 8.0
    """Side-step only for obstacles closer than this [m]."""
    max_brake: float = 4.0
    """Physical braking limit [m/s^2]."""
    corridor_margin: float = 0.15
    """Extra lateral clearance [m]."""
    hard_margin: float = 0.2
    """Emergency stop margin [m]."""

    def __post_init__(self) -> None:
        _check_positive(
            self,
            tuple(
                f.name
                for f in fields(self)
                if f.name not in ("hard_margin", "corridor_margin", "max_shift")
            ),
        )
        if self.hard_margin < 0 or self.corridor_margin < 0 or self.max_shift < 0:
            raise ConfigError("CyclistParams margins and max_shift must be >= 0")
        if self.speed_min > self.speed_max:
            raise ConfigError("CyclistParams.speed_min must be <= speed_max")

    def as_array(self) -> np.ndarray:
        """The kernel's float64 parameter vector (indices ``C_*``)."""
        return np.array(
            [
                self.accel,
                self.decel,
                self.min_gap,
                self.headway,
                self.delta,
                self.lookahead,
                self.sample_step,
                self.edge_margin,
                self.max_shift,
                self.lateral_rate,
                self.avoid_distance,
                self.max_brake,
                self.corridor_margin,
                self.hard_margin,
            ],
            dtype=np.float64,
        )
