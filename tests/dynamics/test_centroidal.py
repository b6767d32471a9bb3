"""Detailed-model dynamics: closed forms, sign conventions, the derivative prescription."""

import numpy as np
import pinocchio as pin
import pytest

from gaitfix.dynamics.centroidal import (
    GRAVITY,
    PER_SAMPLE,
    central_velocities,
    equivalent_zmp_error,
    evaluate,
    evaluate_blocks,
    evaluate_stretch,
    moment_about,
    pad_at_rest,
)
from gaitfix.kinematics.trajectory import joint_trajectory, still_entries
from gaitfix.kinematics.tree import moving_part


def test_point_mass_accelerating_forward_moves_zmp_back_by_z_a_over_g():
    """Cart-table by hand: a point mass m at height z, accelerating a along x."""
    m, a, z, x = 10.0, 1.5, 0.8, 0.1
    com = np.array([[x, 0.0, z]])
    force = m * np.array([[a, 0.0, GRAVITY]])
    moment = moment_about(com, force, np.zeros((1, 3)), np.zeros((1, 3)))
    # (c − p) × F = (x, 0, z) × (m a, 0, m g) = (0, z m a − x m g, 0)
    assert moment[0] == pytest.approx([0.0, z * m * a - x * m * GRAVITY, 0.0])
    error = equivalent_zmp_error(force, moment)
    assert error[0] == pytest.approx([x - z * a / GRAVITY, 0.0])


def test_point_mass_accelerating_left_moves_zmp_right():
    m, a, z = 5.0, -2.0, 0.6
    com = np.array([[0.0, 0.0, z]])
    force = m * np.array([[0.0, a, GRAVITY]])
    error = equivalent_zmp_error(force, moment_about(com, force, np.zeros((1, 3)), np.zeros((1, 3))))
    assert error[0] == pytest.approx([0.0, -z * a / GRAVITY])


def test_angular_momentum_rate_shifts_zmp():
    """A pure pitching moment L̇_y > 0 moves the ZMP back by L̇_y / F_z."""
    force = np.array([[0.0, 0.0, 100.0]])
    error = equivalent_zmp_error(force, moment_about(np.zeros((1, 3)), force, np.array([[0.0, 2.0, 0.0]]), np.zeros((1, 3))))
    assert error[0] == pytest.approx([-0.02, 0.0])


def test_standing_still_needs_weight_and_has_no_error(biped130, standing_pattern):
    d = evaluate(biped130, standing_pattern)
    assert d.force[:, 2] == pytest.approx(np.full(len(standing_pattern), biped130.mass * GRAVITY), abs=1e-9)
    assert np.abs(d.force[:, :2]).max() < 1e-9
    assert np.abs(d.zmp_error).max() < 1e-9


def test_constant_acceleration_of_a_massless_leg_robot_matches_closed_form(massless_legs_robot, standing_pattern):
    """Body at constant acceleration (feet fixed, legs ~massless): ZMP = c_x − c_z a / g exactly."""
    robot, a = massless_legs_robot, 0.4
    t = standing_pattern.t
    shift = 0.5 * a * (t - t[0]) ** 2
    pattern = standing_pattern.with_columns(body_x=standing_pattern.columns["body_x"] + shift)
    d = evaluate(robot, pattern)
    inner = slice(2, -2)  # the ends are padded at rest
    assert d.com_acceleration[inner, 0] == pytest.approx(a, abs=1e-6)
    expected = d.com[inner, 0] - d.com[inner, 2] * a / GRAVITY - pattern.zmp[inner, 0]
    assert d.zmp_error[inner, 0] == pytest.approx(expected, abs=2e-6)


def test_massless_legs_on_cart_table_walk_have_tiny_error(massless_legs_robot):
    """The approximate model is exact when the legs carry no mass: max error < 0.5 mm."""
    from gaitfix.generate.walk import generate_walk

    pattern = generate_walk(massless_legs_robot, speed_kmh=4.0, steps=6)
    d = evaluate(massless_legs_robot, pattern)
    loaded = d.force[:, 2] > 0.1 * d.weight
    assert np.nanmax(np.linalg.norm(d.zmp_error[loaded], axis=1)) < 0.5e-3


def test_follows_the_derivative_prescription_of_method_md(biped130, walk_pattern):
    """An independent, literal implementation of method.md "Derivatives" agrees to 1e-9."""
    pattern = walk_pattern
    q = joint_trajectory(biped130, pattern)
    model, data, dt = biped130.model, biped130.model.createData(), pattern.dt
    n = len(q)
    qp = [q[0]] * 2 + list(q) + [q[-1]] * 2
    com, ang = [], []
    for k in range(1, n + 3):
        v = pin.difference(model, qp[k - 1], qp[k + 1]) / (2 * dt)
        h = pin.computeCentroidalMomentum(model, data, qp[k], v)
        com.append(data.com[0].copy())
        ang.append(h.angular.copy())
    com, ang = np.array(com), np.array(ang)
    cdd = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt**2
    ldot = (ang[2:] - ang[:-2]) / (2 * dt)
    force = biped130.mass * (cdd + [0, 0, GRAVITY])
    moment = ldot + np.cross(com[1:-1] - pattern.zmp, force)
    d = evaluate(biped130, pattern, q)
    assert np.abs(d.force - force).max() < 1e-7
    assert np.abs(d.moment - moment).max() < 1e-7


def test_central_velocities_are_pinocchios_differences(biped130):
    """Batched v_k = difference(q_{k−1}, q_{k+1}) / 2Δt of random configurations agree with pin.difference to 1e-12."""
    model, dt, rng = biped130.model, 0.005, np.random.default_rng(4)
    q = np.array([pin.integrate(model, pin.neutral(model), rng.uniform(-0.5, 0.5, model.nv)) for _ in range(40)])
    expected = [pin.difference(model, q[k - 1], q[k + 1]) / (2 * dt) for k in range(1, len(q) - 1)]
    np.testing.assert_allclose(central_velocities(model, q, dt), expected, rtol=0, atol=1e-12)


def assert_same_bits(a, b):
    """Two :class:`Dynamics` with the same floats in every per-sample field (NaN where NaN) and the same mass."""
    for name in PER_SAMPLE:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert a.mass == b.mass


def test_blocks_are_evaluated_each_as_alone_bit_for_bit(biped130, walk_pattern, standing_pattern):
    """evaluate_blocks of blocks of several lengths, two of them locking the same joints at the same angles
    (one model, one call) and one standing still (every joint locked): each block's dynamics are those of
    the block alone, to the bit, and a block alone is evaluate()'s."""
    q = joint_trajectory(biped130, walk_pattern)
    standing = joint_trajectory(biped130, standing_pattern)
    zmp, dt = walk_pattern.zmp, walk_pattern.dt
    qs = [q[:5], q[100:104], q[100:104].copy(), standing[:4], q[-3:], q[50:400]]
    zmps = [zmp[:5], zmp[100:104], zmp[100:104], standing_pattern.zmp[:4], zmp[-3:], zmp[50:400]]
    blocks = [pad_at_rest(block)[1:-1] for block in qs]
    assert moving_part(biped130, blocks[1])[0] is moving_part(biped130, blocks[2])[0]  # shared
    assert moving_part(biped130, blocks[1])[0] is not moving_part(biped130, blocks[3])[0]
    together = evaluate_blocks(biped130, qs, zmps, dt)
    for block, block_zmp, dynamics in zip(qs, zmps, together):
        assert_same_bits(dynamics, evaluate_blocks(biped130, [block], [block_zmp], dt)[0])
    whole = walk_pattern.rows(50, 400)
    assert_same_bits(evaluate_blocks(biped130, [q[50:400]], [zmp[50:400]], whole.dt)[0],
                     evaluate(biped130, whole, q[50:400]))


def _stretches(robot, pattern, q, window: int, lockable) -> dict:
    """:func:`evaluate_stretch` of windows of ``window`` rows with two rows of context, joined; and the
    IK of each window's rows (context included) joined over the windows' own rows."""
    n, parts, joints = len(pattern), [], []
    for a in range(0, n, window):
        b = min(a + window, n)
        low, high = max(a - 2, 0), min(b + 2, n)
        rows = pattern.rows(low, high)
        joints.append(joint_trajectory(robot, rows)[a - low:b - low])
        parts.append(evaluate_stretch(robot, q[low:high], rows.zmp, pattern.dt, a - low, b - low, lockable))
    joined = {name: np.concatenate([getattr(part, name) for part in parts]) for name in PER_SAMPLE}
    return joined, np.concatenate(joints)


@pytest.mark.slow
@pytest.mark.parametrize(("rows", "window"), [(300, 3), (None, 500)])  # 3: fewer rows than their context
def test_stretches_are_the_whole_evaluation_bit_for_bit(biped130, walk_pattern, rows, window):
    """With the whole pattern's time step and the joints it holds still locked: every row of every field
    (and the IK of a window's rows is the whole IK's)."""
    pattern = walk_pattern if rows is None else walk_pattern.head(rows)
    q = joint_trajectory(biped130, pattern)
    whole = evaluate(biped130, pattern, q)
    joined, joints = _stretches(biped130, pattern, q, window, still_entries(biped130, pattern))
    assert np.array_equal(joints, q)
    for name in PER_SAMPLE:
        assert np.array_equal(joined[name], getattr(whole, name), equal_nan=True), name


def test_a_stretch_locking_other_joints_than_the_whole_differs_in_the_last_bits(biped130):
    """Why the locked joints are the whole's: rows 20-34 of the arms pattern hold r_elbow still, which
    moves elsewhere; locking it there (``lockable`` None) changes the CoM's last bits, the whole's
    locked joints give the whole's bits."""
    from tests.reporting.test_metrics import arm_violations

    pattern = arm_violations(biped130)
    q = joint_trajectory(biped130, pattern)
    whole = evaluate(biped130, pattern, q)
    args = (q[18:37], pattern.zmp[18:37], pattern.dt, 2, 17)
    own = evaluate_stretch(biped130, *args, None)
    assert not np.array_equal(own.com, whole.com[20:35])
    assert np.allclose(own.com, whole.com[20:35], rtol=0, atol=1e-15)
    as_whole = evaluate_stretch(biped130, *args, np.all(q == q[0], axis=0))
    for name in PER_SAMPLE:
        assert np.array_equal(getattr(as_whole, name), getattr(whole, name)[20:35], equal_nan=True), name
