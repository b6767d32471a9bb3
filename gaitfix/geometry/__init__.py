"""Geometry without a robot: rotations and rigid motions of N samples (:mod:`~gaitfix.geometry.lie`,
:mod:`~gaitfix.geometry.columns`), convex polygons (:mod:`~gaitfix.geometry.polygons`) and the
limiter's nearest points (:mod:`~gaitfix.geometry.nearest`)."""
