"""The body's coordinates in their three orders: taken from one another by name."""

import numpy as np

from gaitfix.compensation.knee.stage import UNKNOWNS
from gaitfix.kinematics.body_coordinates import (
    HELD_FROM_KNEE,
    KNEE_FROM_POSE,
    HeldDirection,
    KneeUnknown,
    Pose,
    columns,
    picks,
)
from gaitfix.kinematics.height_hold import DIRECTIONS


def test_orders_are_picked_by_name():
    pose = np.array(columns(Pose))
    assert tuple(pose[KNEE_FROM_POSE]) == columns(KneeUnknown) == UNKNOWNS
    assert tuple(np.array(UNKNOWNS)[HELD_FROM_KNEE]) == columns(HeldDirection) == DIRECTIONS
    assert tuple(pose[picks(Pose, HeldDirection)]) == DIRECTIONS
    assert columns(Pose) == ("body_x", "body_y", "body_z", "body_roll", "body_pitch", "body_yaw")
