"""Gait pattern generators on approximate models (cart-table / LIPM, no knees).

- :func:`preview_control`: Kajita's ZMP preview control of the cart-table model, per axis.
- :func:`generate_walk`: a straight walk for a robot at a given speed, as a validated
  :class:`~gaitfix.pattern.gait_pattern.GaitPattern`; :func:`choose_step_time` tells its step time.
"""

from gaitfix.generate.preview import PreviewGains, preview_control, preview_gains
from gaitfix.generate.walk import choose_step_time, generate_walk

__all__ = ["PreviewGains", "choose_step_time", "generate_walk", "preview_control", "preview_gains"]
