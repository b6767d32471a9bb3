"""gaitfix.visuals.joint_effort: ``/robot/joint_effort`` valid by its schema, its ratios the report's
(``effort_ratios`` of the whole pattern's joint torques) at every row, block boundaries included."""

from __future__ import annotations

import numpy as np
import pytest
from foxglove_messages import decoded_messages

from gaitfix.dynamics.centroidal import evaluate
from gaitfix.dynamics.joint_torques import contact_flags, joint_torques
from gaitfix.errors import ConfigError
from gaitfix.io import read_pattern
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.reporting.joint_limits import JointLimits
from gaitfix.reporting.metrics import report
from gaitfix.visuals.channels import open_visual_writer, write_visual_pattern
from gaitfix.visuals.joint_effort import EFFORT_TOPIC, MAX_RATIO, effort_schema


def _effort(messages, robot) -> tuple[np.ndarray, np.ndarray]:
    """``/robot/joint_effort``'s ratios (N, J) in the order of ``effort_joints`` and their ``max_ratio`` (N,)."""
    joints = JointLimits(robot).effort_joints()
    efforts = [m for _, m in messages[EFFORT_TOPIC]]
    assert all(list(m) == [MAX_RATIO, *joints] for m in efforts)
    return np.array([[m[name] for name in joints] for m in efforts]), np.array([m[MAX_RATIO] for m in efforts])


def _report_ratios(robot, pattern, q) -> np.ndarray:
    """``effort_ratios`` of the whole pattern's joint torques, as ``gaitfix report`` bounds them."""
    return JointLimits(robot).effort_ratios(joint_torques(robot, q, contact_flags(pattern), pattern.dt))


def test_joint_effort_is_the_reports(biped130, walk_pattern, tmp_path):
    """One block (the whole pattern): at random samples and the ends, the report's ratios; its worst the report's."""
    dynamics = evaluate(biped130, walk_pattern)
    path = tmp_path / "walk.mcap"
    write_visual_pattern(walk_pattern, path, biped130, dynamics=dynamics)
    messages = decoded_messages(path)  # every message validated against its schema
    assert [ns for ns, _ in messages[EFFORT_TOPIC]] == [round(t * 1e9) for t in walk_pattern.t.tolist()]
    ratios, largest = _effort(messages, biped130)
    expected = _report_ratios(biped130, walk_pattern, dynamics.q)
    samples = np.r_[0, np.random.default_rng(19).choice(len(walk_pattern), 40, replace=False), len(walk_pattern) - 1]
    np.testing.assert_allclose(ratios[samples], expected[samples], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ratios, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(largest, expected.max(axis=1), rtol=0, atol=1e-9)
    summary = report(walk_pattern, biped130, dynamics=dynamics).summary["joint_limits"]
    assert round(float(largest.max()), 6) == summary["worst_effort_ratio"]


def test_joint_effort_across_blocks(biped130, walk_pattern, tmp_path):
    """Blocks of any length (one row too): each row's ratios as the whole pattern's, at every boundary."""
    pattern = walk_pattern.rows(0, 600)
    dynamics = evaluate(biped130, pattern)
    bounds = [0, 1, 2, 3, 250, 251, 599, 600]
    path = tmp_path / "blocks.mcap"
    with open_visual_writer(path, biped130) as writer:
        for a, b in zip(bounds, bounds[1:]):
            writer.write(pattern.rows(a, b), dynamics.rows(a, b))
    messages = decoded_messages(path)
    assert [ns for ns, _ in messages[EFFORT_TOPIC]] == [round(t * 1e9) for t in pattern.t.tolist()]
    ratios, _ = _effort(messages, biped130)
    np.testing.assert_allclose(ratios, _report_ratios(biped130, pattern, dynamics.q), rtol=0, atol=1e-9)


@pytest.mark.slow
def test_joint_effort_of_a_windowed_compensation(biped130, walk_pattern, tmp_path):
    """``compensate`` window by window (as a long pattern runs): the file's ratios are the report's of the file,
    at the windows' boundaries too."""
    from gaitfix.compensation.windows import compensate_windows

    path, window = tmp_path / "windows.mcap", 500
    with open_visual_writer(path, biped130) as writer:
        compensate_windows(walk_pattern, biped130, writer.write, window=window)
    written = read_pattern(path)
    ratios, largest = _effort(decoded_messages(path), biped130)
    expected = _report_ratios(biped130, written, joint_trajectory(biped130, written))
    edges = np.r_[[k + d for k in range(window, len(written), window) for d in (-1, 0)]]
    samples = np.r_[edges, np.random.default_rng(19).choice(len(written), 40, replace=False)]
    np.testing.assert_allclose(ratios[samples], expected[samples], rtol=0, atol=1e-9)
    np.testing.assert_allclose(ratios, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(largest, expected.max(axis=1), rtol=0, atol=1e-9)


def test_effort_schema_names_the_joints():
    schema = effort_schema(["l_knee", "r_knee"])
    assert schema["required"] == [MAX_RATIO, "l_knee", "r_knee"] and not schema["additionalProperties"]
    with pytest.raises(ConfigError, match="max_ratio"):
        effort_schema(["l_knee", MAX_RATIO])
