"""``/robot/joint_effort``: the joint torques against their URDF effort limits, one message a sample.

Per sample, each actuated joint with an effort limit (:meth:`~gaitfix.reporting.joint_limits.JointLimits.effort_joints`)
gets a property under its name, and ``max_ratio`` their largest:

    ratio_j = |τ_j| / effort_j        (JSON numbers, 12 significant digits)

``τ`` are the joint torques ``gaitfix report`` bounds (:mod:`~gaitfix.dynamics.joint_torques`, by
:func:`~gaitfix.dynamics.joint_torques.stretch_torques`): row ``k`` needs the configurations ``q_{k−1}`` and
``q_{k+1}`` (central differences), so a block's last row is held back and written with the next block, the
last one on :meth:`EffortChannel.close`, padded at rest after it as the report pads the pattern's end. The
sample period is that of the rows so far, ``(t_last − t_first) / (n − 1)``
(:attr:`~gaitfix.pattern.gait_pattern.GaitPattern.dt` of the whole pattern once every row is in).
"""

from __future__ import annotations

import json

import numpy as np

from gaitfix.dynamics.joint_torques import contact_flags, stretch_torques
from gaitfix.errors import ConfigError
from gaitfix.io.mcapfile import McapWriter
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.joint_limits import JointLimits

EFFORT_TOPIC = "/robot/joint_effort"
MAX_RATIO = "max_ratio"
"""The ``/robot/joint_effort`` field of the largest ratio over the joints."""


def effort_schema(joints: list[str]) -> dict:
    """The JSON Schema of ``/robot/joint_effort`` for the effort-limited ``joints`` (:data:`MAX_RATIO` and one
    property per joint, each ``|τ| / effort`` ≥ 0).

    Raises:
        ConfigError: A joint named :data:`MAX_RATIO`.
    """
    if MAX_RATIO in joints:
        raise ConfigError(f"joint {MAX_RATIO!r}: its name is the /robot/joint_effort field of the largest ratio; "
                          "rename the joint in the URDF")
    ratio = {"type": "number", "minimum": 0}
    return {"title": "gaitfix.JointEffort",
            "description": "Per-sample |joint torque| / URDF effort limit of each effort-limited joint, and their largest",
            "type": "object", "properties": {MAX_RATIO: ratio, **{name: ratio for name in joints}},
            "required": [MAX_RATIO, *joints], "additionalProperties": False}


class EffortChannel:
    """The ``/robot/joint_effort`` messages of a pattern written block by block (module docstring).

    Args:
        writer: The open MCAP writer of the pattern; its ``rows`` count the rows written so far.
        robot: The :class:`~gaitfix.model.robot.Robot`; it must have an effort-limited joint.
    """

    def __init__(self, writer: McapWriter, robot):
        self.writer, self.robot = writer, robot
        self._limits = JointLimits(robot)
        joints = self._limits.effort_joints()
        self._channel = writer.add_channel(EFFORT_TOPIC, "gaitfix.JointEffort", "jsonschema",
                                           json.dumps(effort_schema(joints)).encode(), "json")
        self._template = "{" + ",".join(json.dumps(name) + ":%.12g" for name in [MAX_RATIO, *joints]) + "}"
        self._count = 0  # messages written
        self._held: tuple[np.ndarray, np.ndarray, int] | None = None  # last ≤ 2 configurations, last row's flags, ns
        self._t_first = self._t_last = 0.0

    def add(self, block: GaitPattern, q: np.ndarray, times: list[int]) -> None:
        """After the pattern writer wrote ``block``: the messages of the row held back and of the block's rows but
        its last (held back), of the block's configurations ``q`` (n, nq) at log ``times`` (n) [ns]."""
        if not len(block):
            return
        if self._held is None:
            self._t_first = float(block.t[0])
            held_q, held_contact, held_times = q[:0], np.zeros((0, 2), bool), []
        else:
            held_q, flags, ns = self._held
            held_contact, held_times = flags[None], [ns]
        self._t_last = float(block.t[-1])
        rows = np.concatenate([held_q, q])
        contact = np.concatenate([held_contact, contact_flags(block)])
        start = len(held_q) - len(held_times)  # the held row's index in rows (0: none, or the pattern's first)
        if len(contact) > 1:
            self._write(stretch_torques(self.robot, rows, contact[:-1], self._dt(), start, len(rows) - 1),
                        held_times + times[:-1])
        self._held = (rows[-2:].copy(), contact[-1].copy(), times[-1])

    def close(self) -> None:
        """The last row's message, the trajectory padded at rest after it."""
        if self._held is not None:
            q, flags, ns = self._held
            self._held = None
            self._write(stretch_torques(self.robot, q, flags[None], self._dt(), len(q) - 1, len(q)), [ns])

    def _dt(self) -> float:
        """The sample period [s] of the rows so far, as :attr:`~gaitfix.pattern.gait_pattern.GaitPattern.dt` of them."""
        rows = self.writer.rows
        return (self._t_last - self._t_first) / (rows - 1) if rows > 1 else 0.0

    def _write(self, torques: np.ndarray, times: list[int]) -> None:
        """The messages of joint torques (K, nv) at ``times`` (K) [ns]."""
        ratios = self._limits.effort_ratios(torques)
        values = np.column_stack([ratios.max(axis=1), ratios]).tolist()
        template = self._template
        self.writer.add_messages(self._channel, times, [(template % tuple(row)).encode() for row in values],
                                 self._count)
        self._count += len(times)
