"""The choices a compensation run takes, by name: what the command line and the robot config offer.

Light on purpose (no model, no numpy): the command line builds its options from these names
before anything heavy is imported.
"""

from __future__ import annotations

PATTERN_MODELS = ("auto", "telescopic", "whole-body")
"""The approximate models a pattern may be declared as (``--pattern-model``, ``[compensation] pattern_model``)."""

FF_VARIANTS = ("ff1", "ff2", "ff3", "off")
"""The feedforward variants (paper Sec. IV: FF-1 no limits, FF-2 friction, FF-3 friction and the
support polygon), or no feedforward (``--ff``)."""
