"""The visual channels of a gaitfix MCAP: the robot walking, the pattern's points, plottable metrics.

Beside ``/gait/pattern`` and ``/tf`` (:mod:`gaitfix.io.mcapfile`), a pattern written with a robot
carries (log time = publish time = the sample's ``round(t · 1e9)`` ns, REP-103 axes):

- ``/tf`` (``foxglove.FrameTransforms``, protobuf, in place of the pattern writer's JSON one): per
  sample every URDF link's transform in its parent link, the root link's in ``world``
  (:mod:`gaitfix.visuals.links`), then the pattern writer's frames ``body``, ``lfoot``, ``rfoot``
  (``pattern/body``, … where the URDF has a link of that name) as it writes them, then the
  scene's points in ``world`` (translation [m], identity rotation but ``friction``'s, x along ``F_xy``):
  ``zmp_desired`` (``zmp_x, zmp_y``), ``zmp_input`` (``zmp0_x, zmp0_y``, when the pattern has them),
  ``zmp_detailed`` (``p + Δ``, Δ the detailed model's equivalent ZMP error, 0 where ``F_z ≤ 0``, as
  :meth:`~gaitfix.reporting.metrics.ReportAccumulator.add`), ``com`` (``c``), ``com_ground`` (``c``
  at the desired ZMP's height), ``friction`` (``zmp_detailed`` plus the friction use as a
  vector, :mod:`gaitfix.visuals.scene`) and, from ``gaitfix replay --mcap``, ``cop_measured`` (the
  simulation's centre of pressure on the ground; 1 m below the desired ZMP where it has none);
- ``/gait/scene`` (``foxglove.SceneUpdate``, protobuf): :mod:`gaitfix.visuals.scene`;
- ``/gait/metrics`` (``gaitfix.GaitMetrics``, JSON, :data:`METRICS_SCHEMA`): per sample the ZMP
  error [mm], the friction ratio ``|F_xy| / F_z`` and use (over μ), and the pattern's
  pendulum and flywheel states when it has them (``pend_*`` [m], ``wheel_*`` [rad]); null where
  ``F_z ≤ 0``;
- ``/robot/joint_effort`` (``gaitfix.JointEffort``, JSON; when the URDF gives an actuated joint an effort
  limit): per sample ``|τ_j| / effort_j`` of each such joint and their largest, the torques the report
  bounds, across block boundaries too (:mod:`gaitfix.visuals.joint_effort`);
- ``/robot_description`` (``std_msgs/String``-shaped JSON, once at the first sample) and an
  attachment: the robot's URDF text, its mesh visuals as boxes (:mod:`gaitfix.visuals.urdf_primitives`), for
  Foxglove's URDF layer;
- ``/gait/stages`` (``gaitfix.StageTable``, JSON, :data:`STAGES_SCHEMA`; a compensation's output only, once
  at the first sample, written at the end): the stage table ``gaitfix compensate`` prints, one object
  per row keyed by the column headers, and its notes.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Iterator

import numpy as np
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from google.protobuf.descriptor_pb2 import FileDescriptorSet

from gaitfix.dynamics.centroidal import Dynamics, evaluate
from gaitfix.dynamics.support import support_polygons
from gaitfix.io import open_pattern_writer
from gaitfix.io.mcapfile import TF_FRAMES, TF_TOPIC, McapWriter, open_mcap_writer, rpy_to_quaternion
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.joint_limits import JointLimits
from gaitfix.reporting.table import STAGE_HEADER, knee_summary_note, padding_note, stage_rows
from gaitfix.visuals.joint_effort import EffortChannel
from gaitfix.visuals.links import WORLD, link_transforms, link_tree
from gaitfix.visuals.scene import FRICTION, FRICTION_RADIUS, POINTS, SceneChanges, point_entities
from gaitfix.visuals.urdf_primitives import primitive_urdf
from gaitfix.visuals.wire import TransformsEncoder

ROBOT_TF_TOPIC = TF_TOPIC
SCENE_TOPIC = "/gait/scene"
METRICS_TOPIC = "/gait/metrics"
DESCRIPTION_TOPIC = "/robot_description"
STAGES_TOPIC = "/gait/stages"
STATE_COLUMNS = ("pend_x", "pend_y", "wheel_pitch", "wheel_roll")
"""The compensation models' states copied to ``/gait/metrics`` when the pattern has them."""
METRIC_FIELDS = ("zmp_error_x_mm", "zmp_error_y_mm", "zmp_error_mm", "friction_ratio", "friction_use")
_NULLABLE = {"type": ["number", "null"]}
METRICS_SCHEMA = {
    "title": "gaitfix.GaitMetrics",
    "description": "Per-sample measures of a gait pattern on the detailed model (SI units but mm for the ZMP error)",
    "type": "object",
    "properties": {**{name: _NULLABLE for name in METRIC_FIELDS}, **{name: {"type": "number"} for name in STATE_COLUMNS}},
    "required": list(METRIC_FIELDS),
    "additionalProperties": False,
}
STAGES_SCHEMA = {
    "title": "gaitfix.StageTable",
    "description": "The stage table of gaitfix compensate: one row per stage, cells as printed",
    "type": "object",
    "properties": {"stages": {"type": "array", "items": {"type": "object", "additionalProperties": {"type": "string"}}},
                   "notes": {"type": "array", "items": {"type": "string"}}},
    "required": ["stages", "notes"],
}
DESCRIPTION_SCHEMA = {"title": "std_msgs/String", "type": "object", "properties": {"data": {"type": "string"}},
                      "required": ["data"]}


def descriptor_set(message_class) -> bytes:
    """The serialized ``FileDescriptorSet`` of a protobuf message class: its file and every file it imports
    (dependencies first), the schema data MCAP's ``protobuf`` encoding takes."""
    files, seen = FileDescriptorSet(), set()

    def add(file) -> None:
        if file.name in seen:
            return
        seen.add(file.name)
        for dependency in file.dependencies:
            add(dependency)
        file.CopyToProto(files.file.add())

    add(message_class.DESCRIPTOR.file)
    return files.SerializeToString()


def log_times(t: np.ndarray) -> list[int]:
    """``round(t · 1e9)`` [ns] per sample, as ``/gait/pattern``'s (the pattern writer checks the range)."""
    return [round(v * 1e9) for v in t.tolist()]


def _cells(values: np.ndarray) -> list[str]:
    """Floats as JSON text (``repr``), NaN as ``null``."""
    return ["null" if math.isnan(v) else repr(v) for v in values.tolist()]


def pattern_frame(name: str, links: tuple[str, ...]) -> str:
    """The frame id of the pattern's frame ``name`` (``body``, ``lfoot``, ``rfoot``): itself, or ``pattern/name``
    when the URDF has a link of that name."""
    return f"pattern/{name}" if name in links else name


class VisualWriter:
    """A pattern writer that also writes the visual channels of each block (module docstring).

    Args:
        writer: The open MCAP writer of the pattern, made without its ``/tf`` (``frames=False``).
        robot: The :class:`~gaitfix.model.robot.Robot` whose URDF the links are.
        measured: Each block comes with a measured centre of pressure (``cop_measured``).
    """

    def __init__(self, writer: McapWriter, robot, measured: bool = False):
        self.writer, self.robot, self.measured = writer, robot, measured
        tree = link_tree(robot)
        self._links = len(tree.names)
        self._points: list[str] | None = None
        self._encoder: TransformsEncoder | None = None
        self._scene = SceneChanges()
        self._tf = writer.add_channel(ROBOT_TF_TOPIC, "foxglove.FrameTransforms", "protobuf",
                                      descriptor_set(FrameTransforms), "protobuf")
        self._scene_channel = writer.add_channel(SCENE_TOPIC, "foxglove.SceneUpdate", "protobuf",
                                                 descriptor_set(SceneUpdate), "protobuf")
        self._metrics = writer.add_channel(METRICS_TOPIC, "gaitfix.GaitMetrics", "jsonschema",
                                           json.dumps(METRICS_SCHEMA).encode(), "json")
        self._description = writer.add_channel(DESCRIPTION_TOPIC, "std_msgs/String", "jsonschema",
                                               json.dumps(DESCRIPTION_SCHEMA).encode(), "json")
        self._urdf = primitive_urdf(robot)
        writer.attach(robot.config.urdf.name, "application/xml", self._urdf.encode())
        self._scene_count = 0
        self._template = ""
        self._first_ns = 0
        self._effort = EffortChannel(writer, robot) if JointLimits(robot).effort_joints() else None

    @property
    def metadata(self) -> dict:
        """The MCAP ``gaitfix`` metadata record's entries (the pattern writer's)."""
        return self.writer.metadata

    def write(self, block: GaitPattern, dynamics: Dynamics, cop: np.ndarray | None = None) -> None:
        """Append the rows of ``block`` (the pattern writer's :meth:`~gaitfix.io.writer.BlockWriter.write`) and
        their visual messages, from their detailed-model ``dynamics`` (the rows of the whole pattern's
        :func:`~gaitfix.dynamics.centroidal.evaluate`) and, when ``measured``, the measured centre of pressure
        ``cop`` (n, 2) [m] (NaN where there is none)."""
        first = self.writer.rows
        self.writer.write(block)
        times = log_times(block.t)
        if self._points is None:
            self._start(block, times[0])
        zmp, force = block.zmp, dynamics.force
        error = np.nan_to_num(dynamics.zmp_error)
        detailed = zmp.copy()
        detailed[:, :2] += error
        com = dynamics.com
        ground = np.column_stack([com[:, :2], zmp[:, 2]])
        fz = np.where(force[:, 2] > 0, force[:, 2], np.nan)
        ratio = np.linalg.norm(force[:, :2], axis=1) / fz
        use = ratio / self.robot.config.friction
        friction = detailed.copy()
        friction[:, :2] += np.nan_to_num(FRICTION_RADIUS * force[:, :2] / (self.robot.config.friction * fz[:, None]))
        points = {"zmp_desired": zmp, "zmp_detailed": detailed, "com": com, "com_ground": ground, FRICTION: friction}
        if self.measured:
            missing = np.isnan(cop).any(axis=1)
            points["cop_measured"] = np.column_stack([np.where(missing[:, None], zmp[:, :2], cop),
                                                      zmp[:, 2] - missing.astype(float)])
        if "zmp_input" in self._points:
            points["zmp_input"] = np.column_stack([block.columns["zmp0_x"], block.columns["zmp0_y"], zmp[:, 2]])
        translations, quaternions = link_transforms(self.robot, dynamics.q)
        n = len(times)
        frame_translations = np.stack([np.column_stack([block.columns[f"{frame}_{a}"] for a in "xyz"])
                                       for frame in TF_FRAMES], axis=1)
        frame_quaternions = np.stack([rpy_to_quaternion(np.column_stack([block.columns[f"{frame}_{a}"] for a in
                                                                         ("roll", "pitch", "yaw")]))
                                      for frame in TF_FRAMES], axis=1)
        point_translations = np.stack([points[name] for name in self._points], axis=1)
        point_quaternions = np.zeros((n, len(self._points), 4))
        point_quaternions[:, :, 3] = 1.0
        messages = self._encoder.encode(
            times, np.concatenate([translations, frame_translations, point_translations], axis=1),
            np.concatenate([quaternions, frame_quaternions, point_quaternions], axis=1))
        self.writer.add_messages(self._tf, times, messages, first)
        scene_times, scene = self._scene.updates(times, support_polygons(self.robot, block), zmp[:, 2])
        self.writer.add_messages(self._scene_channel, scene_times, scene, self._scene_count)
        self._scene_count += len(scene)
        error_mm = dynamics.zmp_error * 1e3
        fields = [_cells(error_mm[:, 0]), _cells(error_mm[:, 1]), _cells(np.hypot(error_mm[:, 0], error_mm[:, 1])),
                  _cells(ratio), _cells(use)]
        fields += [list(map(repr, block.columns[name].tolist())) for name in STATE_COLUMNS if name in block.columns]
        template = self._template
        self.writer.add_messages(self._metrics, times, [(template % row).encode() for row in zip(*fields)], first)
        if self._effort is not None:
            self._effort.add(block, dynamics.q, times)

    def close(self) -> None:
        """Write what is held back: the last row's ``/robot/joint_effort``
        (:meth:`~gaitfix.visuals.joint_effort.EffortChannel.close`)."""
        if self._effort is not None:
            self._effort.close()

    def add_stages(self, summary: dict) -> None:
        """The ``/gait/stages`` message of a compensation's summary
        (:meth:`~gaitfix.compensation.stages.Compensation.summary`), at the first sample's time."""
        channel = self.writer.add_channel(STAGES_TOPIC, "gaitfix.StageTable", "jsonschema",
                                          json.dumps(STAGES_SCHEMA).encode(), "json")
        rows = [dict(zip(STAGE_HEADER, row)) for row in stage_rows(summary)]
        notes = [note for note in (padding_note(summary), knee_summary_note(summary)) if note]
        self.writer.add_messages(channel, [self._first_ns], [json.dumps({"stages": rows, "notes": notes}).encode()], 0)

    def _start(self, block: GaitPattern, ns: int) -> None:
        """The first block: the point frames present, the spheres, the URDF on its topic."""
        self._first_ns = ns
        has_input = "zmp0_x" in block.columns and "zmp0_y" in block.columns
        self._points = [name for name in POINTS if (name != "zmp_input" or has_input)
                        and (name != "cop_measured" or self.measured)]
        tree = link_tree(self.robot)
        frames = (tree.pairs + [(WORLD, pattern_frame(name, tree.names)) for name in TF_FRAMES]
                  + [(WORLD, name) for name in self._points])
        self._encoder = TransformsEncoder(frames)
        names = [*METRIC_FIELDS, *(name for name in STATE_COLUMNS if name in block.columns)]
        self._template = "{" + ",".join(json.dumps(name) + ":%s" for name in names) + "}"
        self.writer.add_messages(self._scene_channel, [ns], [point_entities(ns, self._points)], 0)
        self._scene_count = 1
        self.writer.add_messages(self._description, [ns], [json.dumps({"data": self._urdf}).encode()], 0)


class PlainWriter:
    """A pattern writer without visual channels, with :class:`VisualWriter`'s ``write(block, dynamics)``."""

    def __init__(self, writer):
        self.writer = writer

    @property
    def metadata(self) -> dict:
        return self.writer.metadata

    def write(self, block: GaitPattern, dynamics: Dynamics | None = None, cop: np.ndarray | None = None) -> None:
        self.writer.write(block)

    def add_stages(self, summary: dict) -> None:
        """Nothing: no visual channels."""


@contextlib.contextmanager
def open_visual_writer(path: str | os.PathLike, robot=None, metadata: dict | None = None,
                       visuals: bool = True, measured: bool = False) -> Iterator[VisualWriter | PlainWriter]:
    """:func:`~gaitfix.io.open_pattern_writer` of ``path``, with the visual channels when it is an MCAP file,
    ``robot`` is given and ``visuals``; its ``write(block, dynamics)`` takes each block's dynamics (ignored
    without visual channels), the last row's ``/robot/joint_effort`` written on leaving the context
    (:meth:`VisualWriter.close`); ``measured``: as :class:`VisualWriter`'s."""
    if wants_dynamics(path, robot, visuals):
        with open_mcap_writer(path, metadata, frames=False) as writer:
            visual = VisualWriter(writer, robot, measured)
            yield visual
            visual.close()
    else:
        with open_pattern_writer(path, metadata) as writer:
            yield PlainWriter(writer)


def wants_dynamics(path: str | os.PathLike, robot=None, visuals: bool = True) -> bool:
    """Whether :func:`open_visual_writer` of these arguments writes visual channels (so needs the dynamics)."""
    return visuals and robot is not None and os.fspath(path).lower().endswith(".mcap")


def write_visual_pattern(pattern: GaitPattern, path: str | os.PathLike, robot=None, metadata: dict | None = None,
                         visuals: bool = True, dynamics: Dynamics | None = None, stages: dict | None = None,
                         cop: np.ndarray | None = None) -> None:
    """:func:`~gaitfix.io.write_pattern` with the visual channels (:func:`open_visual_writer`); the dynamics
    are evaluated here (legs by IK) unless given; ``stages``: a compensation's summary for ``/gait/stages``;
    ``cop``: a replay's measured centre of pressure (N, 2) [m]."""
    with open_visual_writer(path, robot, metadata, visuals, measured=cop is not None) as writer:
        if isinstance(writer, VisualWriter) and dynamics is None:
            dynamics = evaluate(robot, pattern)
        writer.write(pattern, dynamics, cop)
        if stages is not None:
            writer.add_stages(stages)
