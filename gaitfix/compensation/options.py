"""The choices a compensation run takes: :class:`Options`, and the names the command line and robot config offer.

Light on purpose (no model, no numpy): the command line builds its options from these names
before anything heavy is imported.
"""

from __future__ import annotations

from dataclasses import dataclass

from gaitfix.errors import InputError

PATTERN_MODELS = ("auto", "telescopic", "whole-body")
"""The approximate models a pattern may be declared as (``--pattern-model``, ``[compensation] pattern_model``)."""

FF_VARIANTS = ("ff1", "ff2", "ff3", "off")
"""The feedforward variants (paper Sec. IV: FF-1 no limits, FF-2 friction, FF-3 friction and the
support polygon), or no feedforward (``--ff``)."""

FB_PASSES = 2
"""FB runs its linearised loop this many times, each on the residual of the previous one."""
MAX_REFINE_PASSES = 8
"""Refine repeats the FB pass on the residual at most this many times."""


@dataclass(frozen=True)
class Options:
    """Which stages a compensation runs, and how (``gaitfix compensate``'s ``--knee``, ``--pattern-model``,
    ``--ff``, ``--fb``, ``--refine``).

    Attributes:
        ff: The feedforward variant, one of :data:`FF_VARIANTS` (``"off"``: no FF stage).
        fb: Run the FB stage (:data:`FB_PASSES` loop passes) after FF.
        refine: Repeat the FB pass on the residual (non-causal, offline only; at most
            :data:`MAX_REFINE_PASSES`) until the max ZMP error is below 0.5 mm or stops improving.
        knee: Run the knee bending compensation (Takenaka 2009, Sec. V) before FF.
        pattern_model: The pattern's approximate model (:data:`PATTERN_MODELS`), which decides what the
            knee stage compensates (:mod:`gaitfix.compensation.knee.choice`); None: the robot config's
            ``[compensation] pattern_model``.

    Raises:
        InputError: a value not among the valid ones (named with them).
    """

    ff: str = "ff3"
    fb: bool = True
    refine: bool = False
    knee: bool = True
    pattern_model: str | None = None

    def __post_init__(self):
        if self.ff not in FF_VARIANTS:
            raise InputError(f"--ff {self.ff!r} is not a variant; valid: {', '.join(FF_VARIANTS)}")
        if self.pattern_model is not None and self.pattern_model not in PATTERN_MODELS:
            raise InputError(f"pattern model {self.pattern_model!r} is not one; valid: {', '.join(PATTERN_MODELS)}")
        for name in ("fb", "refine", "knee"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"option {name} = {getattr(self, name)!r} is not one; valid: True, False")

    @classmethod
    def of(cls, ff: str = "ff3", fb: bool = True, refine: bool = False, knee: bool | str = True) -> Options:
        """The options of :func:`gaitfix.compensate`'s keywords: ``knee`` False (or ``"off"``), True (the
        robot config's pattern model) or one of :data:`PATTERN_MODELS`."""
        if knee is False or knee == "off":
            return cls(ff, fb, refine, knee=False)
        return cls(ff, fb, refine, knee=True, pattern_model=None if knee is True else knee)

    def loop_passes(self) -> list[tuple[str, str]]:
        """The causal loop passes in order, each ``(stage name, FF variant)``: FF's, then FB's
        (each FB pass runs FF-3's limiter on the residual)."""
        return [("ff", self.ff)] * (self.ff != "off") + [("fb", "ff3")] * (FB_PASSES if self.fb else 0)

    def summary(self, knee: bool) -> dict:
        """The compensation JSON's ``options`` entry, ``knee``: whether the knee stage ran."""
        return {"knee": knee, "ff": self.ff, "fb": self.fb, "refine": self.refine}
