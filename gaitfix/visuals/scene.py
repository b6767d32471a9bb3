"""``foxglove.SceneUpdate`` messages: the pattern's points, support polygon and friction use in the 3D scene.

The points move with every sample, the polygon changes seldom, so:

- each point of :data:`POINTS` is a sphere entity sent once, at the first sample, locked to a
  frame of its own name (``frame_locked``, lifetime 0: for ever) that the sample's ``/tf``
  message places (:mod:`gaitfix.visuals.channels`);
- the friction use ``u = |F_xy| / (μ F_z)`` is drawn as the friction disc: a circle of radius
  :data:`FRICTION_RADIUS` [m] locked to ``zmp_detailed`` (its edge is u = 1) and the ``friction`` sphere at
  ``zmp_detailed + FRICTION_RADIUS · F_xy / (μ F_z)`` (so at distance ``FRICTION_RADIUS · u`` from the
  ZMP, towards ``F_xy``; on the ZMP where ``F_z ≤ 0``), both sent once;
- the support polygon (:func:`~gaitfix.dynamics.support.support_polygons`, the one ``gaitfix
  report`` measures margins against) is a line loop in ``world`` at the ground, sent when it
  changes and deleted in flight.

Messages are built with the classes of ``foxglove-schemas-protobuf`` (Foxglove's published
schemas); they are few (one per polygon change).
"""

from __future__ import annotations

import math

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

from gaitfix.visuals.links import WORLD

POINTS = {
    "zmp_desired": ((0.1, 0.8, 0.2, 1.0), 0.04),
    "zmp_input": ((0.6, 0.6, 0.6, 0.8), 0.035),
    "zmp_detailed": ((0.9, 0.15, 0.1, 1.0), 0.04),
    "com": ((0.15, 0.35, 0.95, 1.0), 0.06),
    "com_ground": ((0.15, 0.35, 0.95, 0.6), 0.03),
    "friction": ((1.0, 0.5, 0.0, 1.0), 0.025),
    "cop_measured": ((0.6, 0.1, 0.8, 1.0), 0.04),
}
"""Point name (entity id and frame id) to its sphere's colour (r, g, b, a) and diameter [m]."""
POLYGON = "support_polygon"
FRICTION = "friction"
FRICTION_DISC = "friction_disc"
FRICTION_RADIUS = 0.2
"""[m] Radius of the friction disc: the ``friction`` sphere's distance from the ZMP at friction use 1."""
CIRCLE_POINTS = 48
POLYGON_LIFT = 0.001
"""[m] The polygon is drawn this far above the desired ZMP's height (not hidden by a ground plane)."""


def _stamp(message, ns: int) -> None:
    message.timestamp.seconds, message.timestamp.nanos = divmod(ns, 10**9)


def point_entities(ns: int, names: list[str]) -> bytes:
    """The spheres of the points ``names`` (of :data:`POINTS`), each locked to its frame, and the friction disc,
    at ``ns`` [ns]."""
    update = SceneUpdate()
    disc = update.entities.add(frame_id="zmp_detailed", id=FRICTION_DISC, frame_locked=True)
    _stamp(disc, ns)
    circle = disc.lines.add(type=1, thickness=0.004, scale_invariant=False)  # LINE_LOOP
    circle.pose.orientation.w = 1.0
    circle.color.CopyFrom(Color(r=1.0, g=0.5, b=0.0, a=0.7))
    for angle in np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS, endpoint=False).tolist():
        circle.points.add(x=FRICTION_RADIUS * math.cos(angle), y=FRICTION_RADIUS * math.sin(angle))
    for name in names:
        (r, g, b, a), size = POINTS[name]
        entity = update.entities.add(frame_id=name, id=name, frame_locked=True)
        _stamp(entity, ns)
        sphere = entity.spheres.add()
        sphere.pose.orientation.w = 1.0
        sphere.size.x = sphere.size.y = sphere.size.z = size
        sphere.color.CopyFrom(Color(r=r, g=g, b=b, a=a))
    return update.SerializeToString()


def _deletion(ns: int, entity_id: str) -> bytes:
    update = SceneUpdate()
    deletion = update.deletions.add(type=SceneEntityDeletion.MATCHING_ID, id=entity_id)
    _stamp(deletion, ns)
    return update.SerializeToString()


def polygon_entity(ns: int, polygon: np.ndarray | None, height: float) -> bytes:
    """The support polygon (M, 2) [m] as a closed line at ``height + POLYGON_LIFT`` [m]; None: its deletion."""
    if polygon is None:
        return _deletion(ns, POLYGON)
    update = SceneUpdate()
    entity = update.entities.add(frame_id=WORLD, id=POLYGON)
    _stamp(entity, ns)
    line = entity.lines.add(type=1, thickness=0.008, scale_invariant=False)  # LINE_LOOP
    line.pose.orientation.w = 1.0
    line.color.CopyFrom(Color(r=1.0, g=0.75, b=0.1, a=1.0))
    for x, y in np.asarray(polygon, dtype=float).tolist():
        line.points.add(x=x, y=y, z=height + POLYGON_LIFT)
    return update.SerializeToString()


class SceneChanges:
    """The scene updates of consecutive blocks: sent where the support polygon changes."""

    def __init__(self):
        self._polygon: object = ()  # no sample yet: the first one sends

    def updates(self, log_times: list[int], polygons: list, heights: np.ndarray) -> tuple[list[int], list[bytes]]:
        """The (log time [ns], message) of the updates a block of samples needs, in time order.

        Args:
            log_times: The samples' times [ns].
            polygons: Their support polygons (M, 2) [m] or None (flight), samples alike sharing an object.
            heights: The desired ZMP's height [m] per sample.
        """
        times, messages = [], []
        for k, ns in enumerate(log_times):
            polygon = polygons[k]
            if polygon is not self._polygon and not _same(polygon, self._polygon):
                times.append(ns)
                messages.append(polygon_entity(ns, polygon, float(heights[k])))
            self._polygon = polygon
        return times, messages


def _same(a, b) -> bool:
    if a is None or b is None or isinstance(a, tuple) or isinstance(b, tuple):
        return a is b
    return a.shape == b.shape and bool(np.array_equal(a, b))
