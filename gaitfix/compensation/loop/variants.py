"""The loop's variants (Takenaka 2009, Sec. IV A–C and Fig. 10): what each limits, one type each.

A variant limits the force ``F = (F_s, F_l)`` [N] and moment ``M = (M_s, M_l)`` [N·m] the models ask
for at one sample (:class:`SampleLimits`) and says whether a flywheel takes part:

==========  ==================================  ============================================
variant     limits                              flywheel
==========  ==================================  ============================================
FF-1        nothing                             no (the pendulum takes all)
FF-2        friction (Eq. 8: F clamped)         no
FF-3        friction and the support polygon    yes (Eq. 14: what the polygon cuts)
==========  ==================================  ============================================

FB runs FF-3's loop on the residual of the FF-modified pattern. :data:`VARIANTS` holds one of each,
by name; ``code`` numbers the compiled loop's branch of the variant (``_loop.c``'s ``variant``), so
that a new variant is a type here plus its branch there.
"""

from __future__ import annotations

from dataclasses import dataclass

from gaitfix.compensation.loop.limiter import check_slope, limit_force, limit_support
from gaitfix.compensation.loop.limits import PreparedPolygon, friction_boxes

Pair = tuple[float, float]
"""Sagittal and lateral values of one sample."""


@dataclass(frozen=True)
class SampleLimits:
    """What limits one sample's force and moment.

    Attributes:
        fz: Vertical force F_z [N].
        mu_fz: The friction disc's radius ``μ F_z`` [N].
        zmp: The desired ZMP p the moments are about, heading frame [m].
        slopes: The planes' pendulum heights h [m].
        polygon: The shrunk support polygon, or None where the sample is not supported
            (no polygon, or ``F_z ≤ 0``): nothing may be declared there.
    """

    fz: float
    mu_fz: float
    zmp: Pair
    slopes: Pair
    polygon: PreparedPolygon | None


class Variant:
    """A variant of the loop (module docstring).

    Attributes:
        name: Its name (``--ff``).
        code: Its branch in the compiled loop.
        flywheel: Whether the flywheel takes part (else its moments are 0).
    """

    name: str
    code: int
    flywheel: bool = False

    def check(self, slopes: Pair) -> None:
        """Raise ValueError for pendulum heights h [m] the variant cannot limit with (none by default)."""

    def limit(self, force: Pair, moment: Pair, at: SampleLimits) -> tuple[Pair, Pair]:
        """The limited ``(F, M)`` of one sample; ValueError where the limiter rejects its inputs."""
        raise NotImplementedError


class FF1(Variant):
    """FF-1 (Sec. IV A): the pendulum alone, nothing limited."""

    name, code = "ff1", 1

    def limit(self, force: Pair, moment: Pair, at: SampleLimits) -> tuple[Pair, Pair]:
        """The force and moment as asked."""
        return force, moment


class FF2(Variant):
    """FF-2 (Sec. IV B): the pendulum alone, its force within friction (Eq. 8); no moment limit."""

    name, code = "ff2", 2

    def limit(self, force: Pair, moment: Pair, at: SampleLimits) -> tuple[Pair, Pair]:
        """``F_j`` clamped to ``±half_j`` (:func:`~gaitfix.compensation.loop.limits.friction_boxes`, 0 where
        not supported) by :func:`~gaitfix.compensation.loop.limiter.limit_force`; the moment as asked."""
        half = friction_boxes(*force, at.mu_fz) if at.polygon is not None else (0.0, 0.0)
        return (limit_force(force[0], -half[0], half[0]), limit_force(force[1], -half[1], half[1])), moment


class FF3(Variant):
    """FF-3 (Sec. IV C, Fig. 10): pendulum and flywheel, friction and the support polygon of both planes."""

    name, code, flywheel = "ff3", 3, True

    def check(self, slopes: Pair) -> None:
        """Raise ValueError unless both heights are finite and ``≥ 0``
        (:func:`~gaitfix.compensation.loop.limiter.check_slope`)."""
        for slope in slopes:
            check_slope(slope)

    def limit(self, force: Pair, moment: Pair, at: SampleLimits) -> tuple[Pair, Pair]:
        """:func:`~gaitfix.compensation.loop.limiter.limit_support`; ``F = M = 0`` where not supported."""
        if at.polygon is None:
            return (0.0, 0.0), (0.0, 0.0)
        f_s, m_s, f_l, m_l = limit_support(force[0], moment[0], force[1], moment[1], *at.slopes, at.fz, at.mu_fz,
                                           *at.zmp, at.polygon)
        return (f_s, f_l), (m_s, m_l)


VARIANTS: dict[str, Variant] = {variant.name: variant for variant in (FF1(), FF2(), FF3())}
"""The variants by name."""


def variant_named(name: str) -> Variant:
    """The variant called ``name``; ValueError naming the valid ones for another."""
    if name not in VARIANTS:
        raise ValueError(f"variant {name!r}; valid: {', '.join(VARIANTS)}")
    return VARIANTS[name]
