"""The cart-table walk generator (gaitfix.generate.walk) on biped130."""

import numpy as np
import pinocchio as pin
import pytest

from gaitfix.errors import InputError
from gaitfix.generate import choose_step_time, generate_walk
from gaitfix.generate.footsteps import advance_fraction, heading_change
from gaitfix.generate.preview import GRAVITY
from gaitfix.generate.walk import REACH_LIMIT, body_to_com_at_rest, cadence_step_time, leg_extension, sole_clearance
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.kinematics.trajectory import joint_trajectory
from gaitfix.pattern.columns import FOOT_PREFIX, POSE_SUFFIXES

CASES = [(4.0, 12), (2.0, 10)]  # (speed [km/h], steps)
COLUMNS = (
    ["t", "zmp_x", "zmp_y"]
    + [f"{p}_{s}" for p in ("body", "lfoot", "rfoot") for s in POSE_SUFFIXES]
    + ["lfoot_contact", "rfoot_contact", "fz"]
)


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]:g}kmh-{c[1]}steps")
def walk(request, biped130):
    speed, steps = request.param
    return speed, steps, generate_walk(biped130, speed, steps)


def contacts(pattern) -> np.ndarray:
    """Contact flags, shape (N, 2): left, right."""
    return pattern.stack("lfoot_contact", "rfoot_contact")


def touchdowns(pattern) -> np.ndarray:
    """Sample indices where a foot comes into contact, in time order."""
    flags = contacts(pattern)
    return np.sort(np.concatenate([np.flatnonzero(np.diff(flags[:, i]) > 0) + 1 for i in range(2)]))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """z of the cross product of 2D vectors (…, 2)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise hull of 2D points (monotone chain)."""
    pts = sorted(map(tuple, points))

    def half(seq):
        out = []
        for p in seq:
            while len(out) >= 2 and cross(np.subtract(out[-1], out[-2]), np.subtract(p, out[-2])) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.array(half(pts) + half(pts[::-1]))


def inside_convex(point: np.ndarray, polygon: np.ndarray, tolerance: float = 1e-9) -> bool:
    """Whether ``point`` lies in the counter-clockwise convex ``polygon`` (edges included)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    rel = point - polygon
    return bool(np.all(cross(edges, rel) >= -tolerance))


def test_columns_time_and_source(walk, biped130):
    speed, steps, pattern = walk
    assert list(pattern.columns) == COLUMNS
    assert pattern.source == f"generate walk {speed!r} km/h"
    assert np.array_equal(pattern.t, np.arange(len(pattern)) * 0.005)
    assert np.all(pattern.columns["fz"] == biped130.mass * GRAVITY)
    for prefix in FOOT_PREFIX.values():
        for s in ("roll", "pitch", "yaw"):
            assert np.all(pattern.columns[f"{prefix}_{s}"] == 0.0)
    for s in ("roll", "pitch", "yaw"):
        assert np.all(pattern.columns[f"body_{s}"] == 0.0)
    assert np.all(pattern.columns["body_z"] == standard_posture(biped130).body_position[2])


def test_starts_and_ends_at_rest_in_double_support(walk, biped130):
    _, _, pattern = walk
    k = int(round(0.5 / pattern.dt))
    velocity = np.gradient(pattern.body_position[:, :2], pattern.dt, axis=0)
    assert np.abs(velocity[: k + 1]).max() < 5e-3  # [m/s]
    assert np.abs(velocity[-k - 1 :]).max() < 5e-3
    assert np.abs(velocity[-1]).max() < 2e-6  # at rest where method.md pads the end at rest
    flags = contacts(pattern)
    assert np.all(flags[: k + 1] == 1.0) and np.all(flags[-k - 1 :] == 1.0)
    for side in FOOT_PREFIX:
        assert np.array_equal(pattern.foot(side).position[0], standard_posture(biped130).feet[side])
    left, right = pattern.foot("left").position[-1], pattern.foot("right").position[-1]
    assert left[0] == right[0]  # side by side
    # The detailed model stands with its CoM over the feet's midpoint: no dynamics error at rest.
    standard = standard_posture(biped130)
    midpoint = 0.5 * (standard.feet["left"] + standard.feet["right"])
    q = joint_trajectory(biped130, pattern.head(2))
    com = pin.centerOfMass(biped130.model, biped130.model.createData(), q[0])
    assert com[:2] == pytest.approx(midpoint[:2], abs=1e-9)
    assert pattern.body_position[0, 2] == standard.body_position[2]


def test_contacts_and_foot_heights(walk):
    _, _, pattern = walk
    flags = contacts(pattern)
    assert set(np.unique(flags)) <= {0.0, 1.0}
    assert np.all(flags.max(axis=1) == 1.0)  # never in flight
    for side in FOOT_PREFIX:
        foot = pattern.foot(side)
        assert np.all(foot.position[:, 2] >= 0.0)
        assert np.all(foot.position[foot.contact, 2] == 0.0)
        assert foot.position[:, 2].max() == pytest.approx(0.04, abs=2e-3)
        # in contact the foot does not slide
        held = foot.contact[1:] & foot.contact[:-1]
        assert np.all(np.diff(foot.position, axis=0)[held] == 0.0)


def body_speed(pattern, a: int, b: int) -> float:
    """Average forward body speed [m/s] from sample a to sample b."""
    return (pattern.body_position[b, 0] - pattern.body_position[a, 0]) / (pattern.t[b] - pattern.t[a])


def test_step_count_and_speed(walk, biped130):
    speed, steps, pattern = walk
    down = touchdowns(pattern)
    assert len(down) == steps
    # Walking phase: the full-length steps but the first and last of them (the body still
    # speeds up after the half first step and already slows down for the ramp to the stop).
    full = [i for i in range(steps) if advance_fraction(i, steps) == 1.0]
    assert body_speed(pattern, down[full[0]], down[full[-1] - 1]) == pytest.approx(speed / 3.6, rel=0.10)
    front = np.maximum(pattern.foot("left").position[down, 0], pattern.foot("right").position[down, 0])
    assert np.all(np.diff(front) >= 0.0)
    length = speed / 3.6 * choose_step_time(biped130, speed, steps)
    assert front[-1] == pytest.approx(length * (steps - 3), rel=1e-9)  # ½ + (steps − 5) + ¾ + ½ + ¼


def test_long_walk_reaches_the_requested_speed(biped130):
    pattern = generate_walk(biped130, 4.0, 24)
    down = touchdowns(pattern)
    assert body_speed(pattern, down[9], down[13]) == pytest.approx(4.0 / 3.6, rel=0.01)


def test_legs_reach_by_ik(walk, biped130):
    _, _, pattern = walk
    assert leg_extension(biped130, pattern.columns) <= REACH_LIMIT
    q = joint_trajectory(biped130, pattern)
    assert q.shape == (len(pattern), biped130.model.nq) and np.all(np.isfinite(q))


@pytest.mark.slow
def test_desired_zmp_inside_support_polygon(walk, biped130):
    _, _, pattern = walk
    corners = {side: biped130.legs[side].sole_corners[:, :2] for side in FOOT_PREFIX}
    feet = {side: pattern.foot(side) for side in FOOT_PREFIX}
    zmp = pattern.zmp[:, :2]
    outside = []
    for k in range(len(pattern)):
        points = [feet[s].position[k, :2] + corners[s] for s in FOOT_PREFIX if feet[s].contact[k]]
        if not inside_convex(zmp[k], convex_hull(np.vstack(points))):
            outside.append(k)
    assert outside == []


def test_desired_zmp_is_the_cart_table_zmp(walk, biped130):
    """With ẍ by central differences, ends padded at rest (method.md, "Derivatives")."""
    _, _, pattern = walk
    offset = body_to_com_at_rest(biped130)
    cart = pattern.body_position[:, :2] - offset[:2]
    padded = np.vstack([cart[:1], cart, cart[-1:]])
    acceleration = (padded[2:] - 2.0 * padded[1:-1] + padded[:-2]) / pattern.dt**2
    zmp = cart - (pattern.body_position[0, 2] - offset[2]) / GRAVITY * acceleration
    assert np.abs(zmp - pattern.zmp[:, :2]).max() < 1e-9


@pytest.mark.slow
def test_deterministic(biped130):
    first, second = generate_walk(biped130, 3.0, 6), generate_walk(biped130, 3.0, 6)
    assert list(first.columns) == list(second.columns)
    for name in first.columns:
        assert np.array_equal(first.columns[name], second.columns[name]), name


@pytest.mark.slow
def test_cadence_rule_and_reach_limit(biped130, tmp_path):
    z_c = float(standard_posture(biped130).com[2])  # 0.682 m
    assert cadence_step_time(4.0 / 3.6, z_c) == 0.30  # L = 0.333 m
    assert cadence_step_time(2.0 / 3.6, z_c) == 0.39
    assert choose_step_time(biped130, 4.0, 12) == 0.30
    assert choose_step_time(biped130, 2.0, 10) == 0.39
    # Standing taller, biped130 cannot reach 0.333 m steps: the step time shrinks.
    from robots import copy_biped130

    config = copy_biped130(tmp_path)
    config.write_text(config.read_text().replace("body_height = 0.62", "body_height = 0.675"))
    from gaitfix.model import load_robot

    assert choose_step_time(load_robot(config), 4.0, 12) < cadence_step_time(4.0 / 3.6, 0.731)


@pytest.mark.slow
def test_given_step_time_and_bad_arguments(biped130):
    pattern = generate_walk(biped130, 2.0, 4, step_time=0.5, double_support_ratio=0.3, first_swing="left")
    down = touchdowns(pattern)
    assert pattern.t[down[1]] - pattern.t[down[0]] == pytest.approx(0.5)
    assert pattern.foot("right").contact[down[0] - 5] and not pattern.foot("left").contact[down[0] - 5]
    with pytest.raises(InputError, match="reach|stretches"):
        generate_walk(biped130, 4.0, 12, step_time=0.5)
    bad = ({"speed_kmh": 0.0, "steps": 4}, {"speed_kmh": 2.0, "steps": 1}, {"speed_kmh": 2.0, "steps": 4, "first_swing": "up"})
    for kwargs in bad:
        with pytest.raises(InputError):
            generate_walk(biped130, **kwargs)


# Turning walks -----------------------------------------------------------------------------

TURN_SPEED, TURN_STEPS = 2.0, 10  # [km/h], swings


@pytest.mark.slow
def test_straight_walk_is_the_shipped_sample(biped130):
    """turn = 0 (the default) is the straight generator of before: the shipped 4 km/h sample (0.34 s steps,
    Makefile), made on another machine, to rounding (tolerances.PATTERN_ATOL); turn=0.0 is the default bit for bit."""
    from robots import WALK_4KMH
    from tolerances import assert_patterns_close

    from gaitfix.io import read_pattern

    straight, turned = (generate_walk(biped130, 4.0, 12, step_time=0.34, **turn) for turn in ({}, {"turn": 0.0}))
    assert_patterns_close(straight, read_pattern(WALK_4KMH))
    for name in straight.columns:
        assert turned.columns[name].tobytes() == straight.columns[name].tobytes(), name


@pytest.fixture(scope="module", params=[0.12, -0.12], ids=["left-turn", "right-turn"])
def turning(request, biped130):
    turn = request.param
    return turn, generate_walk(biped130, TURN_SPEED, TURN_STEPS, turn=turn)


def yaws(pattern) -> dict:
    return {side: pattern.foot(side).rpy[:, 2] for side in FOOT_PREFIX}


@pytest.mark.slow
def test_turning_walk_validates(turning, biped130):
    from gaitfix.dynamics.support import check_soles_on_ground
    from gaitfix.pattern.gait_pattern import GaitPattern

    turn, pattern = turning
    assert list(pattern.columns) == COLUMNS
    assert pattern.source == f"generate walk {TURN_SPEED!r} km/h, turning {turn!r} rad/step"
    GaitPattern.from_columns(dict(pattern.columns), pattern.source)  # the contract's checks
    check_soles_on_ground(biped130, pattern)
    assert len(touchdowns(pattern)) == TURN_STEPS
    for prefix in ("body", *FOOT_PREFIX.values()):
        assert np.all(pattern.columns[f"{prefix}_roll"] == 0.0) and np.all(pattern.columns[f"{prefix}_pitch"] == 0.0)
    assert np.all(pattern.columns["body_z"] == standard_posture(biped130).body_position[2])
    assert sole_clearance(biped130, pattern.columns)[0] > 0.02  # [m] soles apart in the ground plane


def test_turning_walk_turns_by_the_turning_steps_and_ends_side_by_side(turning, biped130):
    turn, pattern = turning
    turning_steps = sum(heading_change(i, TURN_STEPS, 1.0) for i in range(TURN_STEPS))
    assert turning_steps == TURN_STEPS - 2  # all but the first and last
    heading = yaws(pattern)
    total = turning_steps * turn
    for side in FOOT_PREFIX:
        assert heading[side][0] == 0.0 and heading[side][-1] == pytest.approx(total, abs=1e-12)
    assert heading["left"][-1] == heading["right"][-1]  # equal yaw
    assert pattern.body_rpy[0, 2] == 0.0 and pattern.body_rpy[-1, 2] == pytest.approx(total, abs=1e-12)
    # Side by side: the left foot the standard spacing to the left of the right, none ahead.
    left, right = pattern.foot("left").position[-1], pattern.foot("right").position[-1]
    forward, across = np.array([np.cos(total), np.sin(total)]), np.array([-np.sin(total), np.cos(total)])
    spacing = standard_posture(biped130).feet["left"][1] - standard_posture(biped130).feet["right"][1]
    assert (left - right)[:2] @ forward == pytest.approx(0.0, abs=1e-12)
    assert (left - right)[:2] @ across == pytest.approx(spacing, abs=1e-12)
    # Each footprint turns by heading_change from the stance foot's yaw; the body turns smoothly along.
    down = touchdowns(pattern)
    for i, k in enumerate(down):
        landed = [side for side in FOOT_PREFIX if not pattern.foot(side).contact[k - 1]]
        stance = "left" if landed == ["right"] else "right"
        expected = heading_change(i, TURN_STEPS, turn)
        assert heading[landed[0]][k] - heading[stance][k] == pytest.approx(expected, abs=1e-12)
    body = pattern.body_rpy[:, 2]
    assert np.all(np.sign(turn) * np.diff(body) >= 0.0)
    for side in FOOT_PREFIX:
        assert np.abs(body - heading[side]).max() <= abs(turn) + 1e-12  # hip yaw within one turn


def test_turning_feet_hold_still_and_flat_in_contact(turning):
    _, pattern = turning
    for side in FOOT_PREFIX:
        foot = pattern.foot(side)
        held = foot.contact[1:] & foot.contact[:-1]
        assert np.all(np.diff(foot.position, axis=0)[held] == 0.0)  # no slide
        assert np.all(np.diff(foot.rpy, axis=0)[held] == 0.0)  # no turn
        assert np.all(foot.position[foot.contact, 2] == 0.0)
        assert foot.position[:, 2].max() == pytest.approx(0.04, abs=2e-3)


def test_turning_swing_yaw_keeps_pace_with_the_swing_position(turning):
    """Yaw and x, y go from lift-off to touchdown with the same smooth-step profile."""
    _, pattern = turning
    for side in FOOT_PREFIX:
        foot = pattern.foot(side)
        lifts = np.flatnonzero(np.diff(foot.contact.astype(int)) < 0)  # last sample in contact
        lands = np.flatnonzero(np.diff(foot.contact.astype(int)) > 0) + 1  # first sample in contact again
        for a, b in zip(lifts, lands):
            pose = np.column_stack([foot.position[:, :2], foot.rpy[:, 2]])[a : b + 1]
            change = pose[-1] - pose[0]
            moving = np.abs(change) > 1e-3
            progress = (pose[:, moving] - pose[0, moving]) / change[moving]
            assert np.abs(progress - progress[:, :1]).max() < 1e-9


def test_turning_desired_zmp_inside_rotated_support_polygon(turning, biped130):
    from gaitfix.dynamics.support import support_polygons
    from gaitfix.geometry.polygons import margins
    _, pattern = turning
    (margin,) = margins(support_polygons(biped130, pattern), pattern.zmp[:, :2])
    assert not np.isnan(margin).any()  # never in flight
    assert margin.min() > 0.05  # [m]: ZMP by the sole's origin in single support (58 mm measured)


def test_turning_legs_reach_by_ik(turning, biped130):
    _, pattern = turning
    assert leg_extension(biped130, pattern.columns) <= REACH_LIMIT
    q = joint_trajectory(biped130, pattern)
    assert q.shape == (len(pattern), biped130.model.nq) and np.all(np.isfinite(q))


@pytest.mark.slow
@pytest.mark.parametrize("turn", [0.12, -0.12])
def test_massless_legs_follow_the_turning_walk_exactly(massless_legs_robot, turn):
    """The CoM offset turns with the body: the cart-table is exact for massless legs (0.022 mm measured;
    an offset that did not turn would err by 7.9 mm)."""
    from gaitfix.dynamics.centroidal import evaluate

    pattern = generate_walk(massless_legs_robot, TURN_SPEED, TURN_STEPS, turn=turn)
    d = evaluate(massless_legs_robot, pattern)
    loaded = d.force[:, 2] > 0.1 * d.weight
    assert loaded.sum() > 0.9 * len(pattern)
    assert np.nanmax(np.linalg.norm(d.zmp_error[loaded], axis=1)) < 0.5e-3


def test_turning_reach_accounts_for_yaw(biped130):
    """The hips turn with the body and the ankles with the soles: an unturned estimate differs."""
    pattern = generate_walk(biped130, TURN_SPEED, TURN_STEPS, turn=0.12)
    unturned = dict(pattern.columns, **{f"{p}_yaw": np.zeros(len(pattern)) for p in ("body", "lfoot", "rfoot")})
    assert leg_extension(biped130, unturned) != pytest.approx(leg_extension(biped130, pattern.columns), abs=1e-4)


@pytest.mark.slow
def test_turning_arguments_and_cli(biped130, tmp_path):
    from click.testing import CliRunner
    from robots import BIPED130

    from gaitfix.cli import cli
    from gaitfix.io import read_pattern

    with pytest.raises(InputError, match="soles overlap"):
        generate_walk(biped130, TURN_SPEED, TURN_STEPS, turn=0.35)
    for bad in (float("nan"), 1.0, -1.0):
        with pytest.raises(InputError, match="turn"):
            generate_walk(biped130, TURN_SPEED, TURN_STEPS, turn=bad)
    out = tmp_path / "turn.csv"
    args = ["generate", "walk", "--robot", str(BIPED130), "--speed", "2", "--steps", "6", "--turn", "-5"]
    args += ["-o", str(out)]
    result = CliRunner().invoke(cli, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    expected = generate_walk(biped130, 2.0, 6, turn=np.radians(-5.0))
    written = read_pattern(out)
    for name in expected.columns:
        assert np.array_equal(written.columns[name], expected.columns[name]), name
    assert written.foot("left").rpy[-1, 2] == pytest.approx(np.radians(-5.0) * 4)


@pytest.mark.slow
def test_cli_step_time_gives_the_steps_and_is_recorded(biped130, tmp_path):
    import json

    from click.testing import CliRunner
    from robots import BIPED130

    from gaitfix.cli import cli
    from gaitfix.io import read_pattern
    from gaitfix.io.mcap_reader import read_metadata

    out = tmp_path / "walk.mcap"
    args = ["generate", "walk", "--robot", str(BIPED130), "--speed", "2", "--steps", "3", "--step-time", "0.5"]
    result = CliRunner().invoke(cli, args + ["-o", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    expected = generate_walk(biped130, 2.0, 3, step_time=0.5)
    written = read_pattern(out)
    for name in expected.columns:
        assert np.array_equal(written.columns[name], expected.columns[name]), name
    lift_offs = np.flatnonzero(np.diff(written.foot("right").contact.astype(int)) < 0)
    touchdowns = np.flatnonzero(np.diff(written.foot("right").contact.astype(int)) > 0)
    assert (touchdowns[0] - lift_offs[0]) * written.dt == pytest.approx(0.5 * 0.8, abs=0.006)  # single support
    assert json.loads(read_metadata(out)["options"])["step_time"] == 0.5
    stretched = CliRunner().invoke(cli, args[:-1] + ["5", "-o", str(tmp_path / "far.csv")])
    assert stretched.exit_code == 2 and "stretches" in stretched.output


@pytest.mark.parametrize("step_time", [1e-3, 0.149, 0.0, -0.5])
def test_a_step_time_shorter_than_any_cadence_is_refused(biped130, step_time):
    """``generate walk --step-time 1e-3`` wrote a walk of steps shorter than its samples' spacing allows."""
    with pytest.raises(InputError, match=r"generate walk: step_time .* s is shorter than 0.15 s"):
        generate_walk(biped130, speed_kmh=2.0, steps=4, step_time=step_time)
