"""The ground under a generated walk along +x: a flight of stairs or a slope (:mod:`gaitfix.generate.walk`).

Both are given in the walk's start frame: the soles stand side by side at ``x = x_f`` [m], on ground
at z = 0, and the walk goes along +x.

**Stairs** (:class:`Stairs`), rise ``r`` [m] (> 0 up, < 0 down) and tread ``d`` [m]: every step but the
last climbs one stair, so a walk of ``n`` steps has ``n − 1`` stairs and ends with the feet together on the
top (or bottom) one, at height ``(n − 1) r``. Step ``i`` (0-based) lands its foot on stair ``i + 1``: each
footprint lies one tread ahead of the one before (``L = d``), the sole's rectangle centred on its tread.
With the rectangle's centre ``c`` [m] ahead of the sole frame (``(x_min + x_max) / 2`` of the robot's sole
rectangle), stair ``k`` (``1 ≤ k ≤ n − 1``) spans

    x_f + c + (k − ½) d  ≤  x  <  x_f + c + (k + ½) d,     at height  z_k = k r,

the last one extending to +∞ and the floor (``k = 0``) to −∞; so the ground height is

    z(x) = r · clip(⌊(x − x_f − c) / d + ½⌋, 0, n − 1).

The edge at ``x_f + c + (k − ½) d`` is stair ``k``'s nose going up and stair ``k − 1``'s going down.

**A slope** (:class:`Slope`) of angle θ [rad] (> 0 up along +x): the plane ``z(x) = (x − x_f) tan θ``
through the start soles; every sole lies on it, pitched by ``−θ`` (``R = Ry(−θ)`` tilts the sole's x axis
up the slope), in contact and in the air.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitfix.errors import InputError
from gaitfix.generate.footsteps import smooth_step

NOSE_LEAD = 0.005
"""[m] A swinging sole is over the next tread's height this far before its toe reaches the nose (going up), and
leaves a tread's height this far after its heel passed the edge (going down)."""
INVERSE_SAMPLES = 20001
"""Samples of μ on [0, 1] through which :meth:`Stairs.swing_rise` inverts it (to 5e-5 in s)."""
TREAD_MARGIN = 0.02
"""[m] A tread is at least the foot's length plus this: 10 mm before the toe and behind the heel."""
MAX_SLOPE = math.radians(20.0)
"""[rad] Steepest slope a walk is generated on (friction μ = 0.7 holds a sole up to 35°)."""


@dataclass(frozen=True)
class Stairs:
    """A flight of ``count`` stairs of ``rise`` [m] (> 0 up) and ``tread`` [m] ahead of the start soles.

    Attributes:
        rise: Height of each stair over the one before [m]; negative: down.
        tread: Length of each tread along x [m]; the footprints' advance.
        first_edge: x [m] of the first stair's edge (``x_f + c + d / 2``, module docstring).
        count: Number of stairs (the walk's steps − 1).
    """

    rise: float
    tread: float
    first_edge: float
    count: int

    pitch = 0.0
    """[rad] The soles' pitch on the stairs: level."""

    def stair(self, x: np.ndarray) -> np.ndarray:
        """Number of the stair under ``x`` [m] (0: the floor before the first), shape of ``x``."""
        return np.clip(np.floor((np.asarray(x, dtype=np.float64) - self.first_edge) / self.tread) + 1.0,
                       0.0, float(self.count))

    def height(self, x: np.ndarray) -> np.ndarray:
        """Ground height [m] at ``x`` [m] (module docstring), shape of ``x``."""
        return self.rise * self.stair(x)

    def highest(self, x_from: np.ndarray, x_to: np.ndarray) -> np.ndarray:
        """Highest ground [m] over each interval ``[x_from, x_to]`` [m] (the stairs are monotone in x)."""
        return np.maximum(self.height(x_from), self.height(x_to))

    def edges(self) -> np.ndarray:
        """x [m] of the stairs' edges, shape (count,)."""
        return self.first_edge + self.tread * np.arange(self.count)

    def swing_rise(self, x_from: float, x_to: float, sole_rect, s: np.ndarray) -> np.ndarray:
        """Height [m] a level sole swinging from ``x_from`` to ``x_to`` [m] has gained at ``s`` ∈ [0, 1] (N,),
        its x following ``x_from + (x_to − x_from) μ(s)`` (:func:`~gaitfix.generate.footsteps.smooth_step`).

        One smooth step of ``rise`` per stair edge the sole crosses. Up, the toe (``x + x_max``) crosses
        them: step ``j`` ends as the toe comes :data:`NOSE_LEAD` short of edge ``j`` and starts where step
        ``j − 1`` ended (the first at lift-off), so the sole is over each tread before it reaches its nose and
        no higher before it must be. Down, mirrored: the heel (``x + x_min``) crosses them, step ``j`` starts
        as the heel is :data:`NOSE_LEAD` past edge ``j`` and ends where step ``j + 1`` starts (the last at
        touchdown). Each step has zero velocity, acceleration and jerk at its ends. The steps add up to the
        swing's height change when it goes from tread centre to tread centre (the walk's footprints).
        """
        travel = x_to - x_from
        edge = x_from + (sole_rect[1] if self.rise > 0 else sole_rect[0])
        edges = self.edges()
        crossed = edges[(edges > edge) & (edges <= edge + travel)]
        grid = np.linspace(0.0, 1.0, INVERSE_SAMPLES)
        lead = -NOSE_LEAD if self.rise > 0 else NOSE_LEAD
        times = np.interp(np.clip((crossed - edge + lead) / travel, 0.0, 1.0), smooth_step(grid), grid)
        starts, ends = ((np.concatenate([[0.0], times[:-1]]), times) if self.rise > 0
                        else (times, np.concatenate([times[1:], [1.0]])))
        height = np.zeros(len(s))
        for begin, end in zip(starts, ends):
            height += self.rise * smooth_step(np.clip((s - begin) / max(end - begin, 1e-12), 0.0, 1.0))
        return height

    def describe(self) -> str:
        """``"stairs up 0.08 m x 0.25 m (4)"``: direction, rise, tread and count, for a pattern's source."""
        way = "up" if self.rise > 0 else "down"
        return f"stairs {way} {abs(self.rise):g} m x {self.tread:g} m ({self.count})"


@dataclass(frozen=True)
class Slope:
    """A plane rising at ``angle`` [rad] along +x through the start soles at ``x = origin`` [m]."""

    angle: float
    origin: float

    @property
    def pitch(self) -> float:
        """[rad] The soles' pitch on the slope, ``−θ``."""
        return -self.angle

    def height(self, x: np.ndarray) -> np.ndarray:
        """Ground height [m] at ``x`` [m]: ``(x − origin) tan θ``, shape of ``x``."""
        return (np.asarray(x, dtype=np.float64) - self.origin) * math.tan(self.angle)

    def describe(self) -> str:
        """``"slope 10.0°"``, for a pattern's source."""
        return f"slope {math.degrees(self.angle):g} deg"


def stairs_for(rise: float, tread: float, steps: int, foot_x: float, sole_rect) -> Stairs:
    """The :class:`Stairs` of a walk of ``steps`` steps from soles at ``foot_x`` [m], sole rectangle
    ``(x_min, x_max, y_min, y_max)`` [m] in the sole frame (module docstring)."""
    centre = 0.5 * (sole_rect[0] + sole_rect[1])
    return Stairs(rise=float(rise), tread=float(tread), first_edge=foot_x + centre + 0.5 * tread, count=steps - 1)


def nose_clearance(stairs: Stairs, x: np.ndarray, z: np.ndarray, sole_rect, airborne: np.ndarray) -> tuple[float, int]:
    """Smallest height [m] of a level swinging sole over the highest stair under it, and its sample.

    ``x``, ``z`` [m] (N,) are the sole frame's position (sole level, heading +x), ``airborne`` (N,) which
    samples swing; the sole's rectangle covers ``[x + x_min, x + x_max]``. Negative: the sole cuts a stair.
    """
    gap = z - stairs.highest(x + sole_rect[0], x + sole_rect[1])
    gap = np.where(airborne, gap, np.inf)
    k = int(np.argmin(gap))
    return float(gap[k]), k


def check_ground(robot, stairs: tuple | None, slope: float, turn: float, leg_length: float) -> None:
    """Raise InputError for a ground :func:`~gaitfix.generate.walk.generate_walk` cannot walk on: stairs
    ``(rise, tread or None)`` [m] and a ``slope`` [rad] together, either with a ``turn``, a rise that is not a
    finite non-zero number or at least ``leg_length`` [m] (thigh + shin), a tread that is not finite or shorter than the
    robot's foot plus :data:`TREAD_MARGIN`, a slope steeper than :data:`MAX_SLOPE`."""
    if stairs is not None and slope:
        raise InputError("generate walk: --stairs and --slope cannot be combined; choose one")
    if (stairs is not None or slope) and turn:
        raise InputError("generate walk: stairs and slopes are walked straight; --turn must be 0 with them")
    if not math.isfinite(slope) or abs(slope) > MAX_SLOPE:
        raise InputError(f"generate walk: slope {math.degrees(slope):g}° is steeper than "
                         f"{math.degrees(MAX_SLOPE):g}° (up or down)")
    if stairs is None:
        return
    rise, tread = stairs
    legs = robot.legs.values()
    if not (math.isfinite(rise) and rise != 0.0):
        raise InputError(f"generate walk: stairs rise must be a finite non-zero number of metres, got {rise!r}")
    if abs(rise) >= leg_length:
        raise InputError(f"generate walk: stairs rise {rise!r} m is beyond what {robot.name}'s legs reach "
                         f"({leg_length:.3g} m thigh + shin)")
    foot = max(leg.sole_rect[1] - leg.sole_rect[0] for leg in legs)
    if tread is not None and not (math.isfinite(tread) and tread >= foot + TREAD_MARGIN - 1e-9):
        raise InputError(f"generate walk: stairs tread {tread!r} m is shorter than {robot.name}'s foot "
                         f"({foot:.3g} m) and {TREAD_MARGIN * 1e3:g} mm to spare")
