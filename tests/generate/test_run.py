"""The running generator (gaitfix.generate.run): flight phases consistent on both models, biped130's legs."""

import numpy as np
import pytest
from click.testing import CliRunner
from robots import BIPED130, PATTERNS

from gaitfix.cli import cli
from gaitfix.dynamics.centroidal import evaluate
from gaitfix.errors import InputError
from gaitfix.generate.preview import GRAVITY
from gaitfix.generate.run import generate_run, run_timing
from gaitfix.generate.walk import body_to_com_at_rest
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.pattern.columns import FOOT_PREFIX, POSE_SUFFIXES

SPEED, STEPS = 6.0, 10  # [km/h], running steps
RUN_6KMH = PATTERNS / "biped130_run_6kmh.csv"
COLUMNS = (
    ["t", "zmp_x", "zmp_y"]
    + [f"{p}_{s}" for p in ("body", "lfoot", "rfoot") for s in POSE_SUFFIXES]
    + ["lfoot_contact", "rfoot_contact", "fz"]
)


@pytest.fixture(scope="module")
def run(biped130):
    return generate_run(biped130, SPEED, STEPS)


@pytest.fixture(scope="module")
def massless_run(massless_legs_robot):
    return generate_run(massless_legs_robot, SPEED, STEPS)


def contacts(pattern) -> np.ndarray:
    return pattern.stack("lfoot_contact", "rfoot_contact")


def phases(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, end)`` sample ranges where ``mask`` holds."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def single_support(pattern) -> np.ndarray:
    return contacts(pattern).sum(axis=1) == 1


def second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    padded = np.concatenate([x[:1], x, x[-1:]])
    return (padded[2:] - 2.0 * x + padded[:-2]) / dt**2


def approximate_com(robot, pattern) -> np.ndarray:
    """The point mass of the approximate model: body minus the rest offset, shape (N, 3)."""
    return pattern.body_position - body_to_com_at_rest(robot)


def test_columns_source_and_upright_body(run):
    assert list(run.columns) == COLUMNS
    assert run.source == f"generate run {SPEED!r} km/h"
    assert np.array_equal(run.t, np.arange(len(run)) * 0.005)
    for prefix in ("body", *FOOT_PREFIX.values()):
        for s in ("roll", "pitch", "yaw"):
            assert np.all(run.columns[f"{prefix}_{s}"] == 0.0)


def test_contact_schedule_has_the_steps_and_their_flights(run, biped130):
    flags, flight, dt = contacts(run), run.in_flight, run.dt
    flights = phases(flight)
    assert len(flights) == STEPS
    stance_time, flight_time = run_timing(SPEED / 3.6, standard_posture(biped130).body_position[2])
    assert (stance_time, flight_time) == (0.16, 0.08)
    assert all(round((b - a) * dt, 9) == flight_time for a, b in flights)
    stances = phases(single_support(run))
    assert len(stances) == STEPS + 1
    assert all(round((b - a) * dt, 9) == stance_time for a, b in stances)
    # stance, flight, stance, ...: each flight between two stances on alternating feet
    for (a, b), (c, _) in zip(stances, flights):
        assert c == b
    sides = [int(np.argmax(flags[a])) for a, _ in stances]
    assert all(s != t for s, t in zip(sides, sides[1:]))
    # the first stance starts from standing, the last ends in standing
    assert np.all(flags[: stances[0][0]] == 1) and np.all(flags[stances[-1][1]:] == 1)
    assert stances[0][0] * dt >= 1.6 and (len(run) - stances[-1][1]) * dt >= 1.5


def test_flight_is_ballistic_on_the_approximate_model(run, biped130):
    flight = run.in_flight
    acc = second_difference(approximate_com(biped130, run), run.dt)[flight]
    assert np.max(np.abs(acc[:, 2] + GRAVITY)) < 1e-9
    assert np.max(np.abs(acc[:, :2])) < 1e-9
    assert np.all(run.columns["fz"][flight] == 0.0)


def test_fz_is_the_approximate_models_vertical_force(run, biped130):
    com = approximate_com(biped130, run)
    fz = run.columns["fz"]
    expected = biped130.mass * (second_difference(com[:, 2], run.dt) + GRAVITY)
    assert np.max(np.abs(fz - expected)) < 1e-8 * biped130.mass * GRAVITY
    assert np.all(fz[~run.in_flight] > 0.0)
    stance = single_support(run)
    assert fz[stance].max() < 3.0 * biped130.mass * GRAVITY


def test_desired_zmp_is_the_point_mass_zmp(run, biped130):
    com = approximate_com(biped130, run)
    acc = second_difference(com, run.dt)
    fz = run.columns["fz"]
    supported = fz > 0.01 * biped130.mass * GRAVITY
    own = com[:, :2] - (com[:, 2] * biped130.mass / np.where(supported, fz, 1.0))[:, None] * acc[:, :2]
    assert np.max(np.abs(own - run.zmp[:, :2])[supported]) < 1e-6
    assert np.allclose(run.zmp[run.in_flight, :2], com[run.in_flight, :2])  # ground projection


def test_massless_legs_detailed_model_follows_exactly(massless_run, massless_legs_robot):
    dynamics = evaluate(massless_legs_robot, massless_run)
    weight = dynamics.weight
    flight = massless_run.in_flight
    assert flight.sum() == STEPS * 16
    assert np.max(np.linalg.norm(dynamics.force[flight], axis=1)) < 1e-6 * weight
    stance = single_support(massless_run) & (dynamics.force[:, 2] > 0.3 * weight)
    assert stance.sum() > STEPS * 20
    assert np.max(np.linalg.norm(dynamics.zmp_error[stance], axis=1)) < 0.5e-3


def test_desired_zmp_inside_the_stance_sole(run, biped130):
    flags, zmp = contacts(run), run.zmp[:, :2]
    for k in np.flatnonzero(single_support(run)):
        side = "left" if flags[k, 0] else "right"
        foot = run.foot(side).position[k]
        x_min, x_max, y_min, y_max = biped130.legs[side].sole_rect
        dx, dy = zmp[k] - foot[:2]
        assert x_min <= dx <= x_max and y_min <= dy <= y_max


def test_feet_flat_and_still_in_contact_and_off_the_ground_in_flight(run):
    flight = run.in_flight
    for side in FOOT_PREFIX:
        foot = run.foot(side)
        assert np.all(foot.position[:, 2] >= 0.0)
        assert np.all(foot.position[foot.contact, 2] == 0.0)
        for a, b in phases(foot.contact):
            assert np.all(foot.position[a:b] == foot.position[a])
        assert not np.any(foot.contact[flight])
        # off the ground, but for the samples right after take-off and before landing
        inner = flight & np.roll(flight, 1) & np.roll(flight, -1)
        assert np.all(foot.position[inner, 2] > 0.0)


def test_starts_and_ends_at_rest_in_double_support(run, biped130):
    com, dt = approximate_com(biped130, run), run.dt
    feet = standard_posture(biped130).feet
    for k, j in ((0, 1), (-2, -1)):
        assert np.all(contacts(run)[k] == 1)
        assert np.max(np.abs(com[j] - com[k])) / dt < 1e-4
    z0 = standard_posture(biped130).body_position[2]
    assert run.body_position[0, 2] == z0 and run.body_position[-1, 2] == z0
    assert np.allclose(run.zmp[0, :2], 0.5 * (feet["left"] + feet["right"])[:2])
    end = 0.5 * (run.foot("left").position[-1] + run.foot("right").position[-1])
    assert np.allclose(run.zmp[-1, :2], end[:2])
    assert np.max(np.abs(com[-1, :2] - end[:2])) < 2e-4  # after 1.5 s standing (the ends padded at rest)
    assert np.allclose(run.columns["fz"][[0, -1]], biped130.mass * GRAVITY)


def test_average_speed_over_the_steady_steps(run, biped130):
    com = approximate_com(biped130, run)
    starts = [a for a, _ in phases(single_support(run))]
    a, b = starts[3], starts[STEPS - 3]  # landings 3 … 7 advance a full step
    speed = (com[b, 0] - com[a, 0]) / (run.t[b] - run.t[a])
    assert speed == pytest.approx(SPEED / 3.6, rel=0.1)


def test_legs_reach_within_the_joint_limits(run, biped130):
    from gaitfix.reporting import report

    limits = report(run, biped130).summary["joint_limits"]  # leg IK over the whole pattern
    assert limits["position_violations"] == 0 and limits["velocity_violations"] == 0


def test_deterministic_and_bad_arguments(run, biped130):
    again = generate_run(biped130, SPEED, STEPS)
    assert all(np.array_equal(again.columns[c], run.columns[c]) for c in run.columns)
    for kwargs in ({"speed_kmh": 0.0}, {"steps": 1}, {"first_swing": "middle"}, {"stance_time": 0.01}):
        with pytest.raises(InputError):
            generate_run(biped130, **{"speed_kmh": SPEED, "steps": STEPS, **kwargs})
    with pytest.raises(InputError, match="legs"):
        generate_run(biped130, 12.0, STEPS)


def test_first_swing_left_mirrors(biped130, run):
    mirrored = generate_run(biped130, SPEED, STEPS, first_swing="left")
    assert np.allclose(mirrored.columns["body_y"], -run.columns["body_y"], atol=1e-12)
    assert np.array_equal(mirrored.columns["lfoot_contact"], run.columns["rfoot_contact"])


def test_cli_writes_the_run(tmp_path, run):
    from gaitfix.io import read_pattern

    out = tmp_path / "run.csv"
    result = CliRunner().invoke(cli, ["generate", "run", "--robot", str(BIPED130), "--speed", "6",
                                      "--steps", str(STEPS), "-o", str(out)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    written = read_pattern(out)
    assert all(np.array_equal(written.columns[c], run.columns[c]) for c in run.columns)


def test_run_is_the_shipped_sample(run):
    """The shipped 6 km/h run (CSV and MCAP, made on another machine) to rounding (tolerances.PATTERN_ATOL)."""
    from tolerances import assert_patterns_close

    from gaitfix.io import read_pattern

    for shipped in (RUN_6KMH, RUN_6KMH.with_suffix(".mcap")):
        assert_patterns_close(run, read_pattern(shipped))
