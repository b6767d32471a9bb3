"""ReportAccumulator: a pattern given as blocks of rows (with their dynamics rows) has report()'s summary of
the whole, to the bit, for any split; and that summary is what numpy computes on the whole arrays (to one unit
of its rounding: numpy sums pairwise, the report exactly)."""

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from robots import PATTERNS, copy_biped130, standing_pattern_of
from tolerances import assert_summaries_close

from gaitfix.compensation.pipeline import compensate
from gaitfix.dynamics.joint_torques import contact_flags, joint_torques
from gaitfix.errors import InputError, PatternError
from gaitfix.io import read_pattern
from gaitfix.model import load_robot
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting.metrics import DEFAULT_MIN_FORCE, ReportAccumulator, report
from gaitfix.reporting.sections import MAX_LISTED_TIMES
from gaitfix.timing import Timer


def accumulated(case, cuts) -> ReportAccumulator:
    """The accumulator given ``case``'s rows split at the row indices ``cuts``."""
    bounds = [0, *sorted(set(cuts) - {0, len(case.pattern)}), len(case.pattern)]
    accumulator = ReportAccumulator(case.robot, case.min_force)
    for a, b in itertools.pairwise(bounds):
        accumulator.add(case.pattern.rows(a, b), case.dynamics.rows(a, b), torques=case.torques[a:b])
    return accumulator


# -- the cases ---------------------------------------------------------------------
class Case:
    def __init__(self, robot, pattern, dynamics=None, min_force=DEFAULT_MIN_FORCE):
        self.robot, self.pattern, self.min_force = robot, pattern, min_force
        self.whole = report(pattern, robot, min_force, dynamics)
        self.dynamics = self.whole.dynamics
        self.torques = joint_torques(robot, self.dynamics.q, contact_flags(pattern), pattern.dt)


def arm_violations(robot) -> GaitPattern:
    """Standing still (every row alike: ties everywhere) with arm joints beyond their limits: r_elbow first in
    time, then l_elbow below its lower limit, then head_yaw (first of the three in actuated_joints) twice at
    the same worst value (a tie: the first one's time is reported)."""
    standing = standing_pattern_of(robot)
    n = len(standing)
    r_elbow, l_elbow, head = np.full(n, -0.3), np.full(n, -0.3), np.zeros(n)
    r_elbow[5:15] = 0.5
    l_elbow[40:50] = -3.0
    head[[70, 90]] = 1.5
    head[71:90] = 1.3
    return standing.with_columns(q_r_elbow=r_elbow, q_l_elbow=l_elbow, q_head_yaw=head)


@pytest.fixture(scope="module")
def cases(biped130, walk_pattern, tmp_path_factory) -> dict[str, Case]:
    walk = Case(biped130, walk_pattern)
    folder = tmp_path_factory.mktemp("slippery")
    worst = walk.whole.summary["friction"]["worst_ratio"]
    text = copy_biped130(folder).read_text().replace("friction = 0.7", f"friction = {0.5 * worst!r}")
    (folder / "biped130.toml").write_text(text)
    fb = compensate(walk_pattern, biped130).stages["fb"]
    run = read_pattern(PATTERNS / "biped130_run_6kmh.csv")
    return {
        "walk": walk,
        "walk slippery": Case(load_robot(folder / "biped130.toml"), walk_pattern, walk.dynamics),
        "walk strict": Case(biped130, walk_pattern, walk.dynamics, min_force=0.9),
        "walk fb": Case(biped130, fb.pattern, fb.dynamics),
        "run": Case(biped130, run, min_force=0.3),
        "arms": Case(biped130, arm_violations(biped130)),
    }


CASES = ("walk", "walk slippery", "walk strict", "walk fb", "run", "arms")


@pytest.mark.slow
def test_the_cases_exercise_every_section(cases):
    """Each merge rule is tried on data that has it: friction violations beyond the listed times, flight,
    transitions, a ZMP shift, joint limits of both kinds."""
    summary = {name: case.whole.summary for name, case in cases.items()}
    assert summary["walk slippery"]["friction"]["violations"] > MAX_LISTED_TIMES
    assert summary["run"]["friction"]["violations"] > 0 and summary["run"]["flight"]["samples"] > 100
    assert summary["run"]["transitions"]["samples"] > 0
    assert summary["walk strict"]["transitions"]["samples"] > MAX_LISTED_TIMES
    assert summary["walk"]["support"]["real_outside"] > 0
    assert summary["walk fb"]["zmp_shift"]["rms_mm"] > 1.0
    limits = summary["arms"]["joint_limits"]
    assert limits["position_violations"] > 0 and limits["velocity_violations"] > 0


# -- any split gives the whole's summary --------------------------------------------
def fixed_splits(n: int) -> dict[str, list[int]]:
    rng = np.random.default_rng(7)
    return {
        "one block": [],
        "rows of 1": list(range(1, n)),
        "1, 1, rest, 1": [1, 2, n - 1],
        "halves": [n // 2],
        "blocks of 1000": list(range(1000, n, 1000)),
        "random 20": sorted(rng.choice(np.arange(1, n), 20, replace=False).tolist()),
    }


@pytest.mark.slow
@pytest.mark.parametrize("split", ["one block", "rows of 1", "1, 1, rest, 1", "halves", "blocks of 1000", "random 20"])
@pytest.mark.parametrize("name", CASES)
def test_blocks_give_the_summary_of_the_whole(cases, name, split):
    case = cases[name]
    assert accumulated(case, fixed_splits(len(case.pattern))[split]).summary() == case.whole.summary


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_random_splits_give_the_summary_of_the_whole(cases, data):
    case = cases[data.draw(st.sampled_from(CASES))]
    n = len(case.pattern)
    cuts = data.draw(st.lists(st.integers(1, n - 1), max_size=30))
    assert accumulated(case, cuts).summary() == case.whole.summary


# -- the summary is numpy's on the whole arrays -------------------------------------------
def _mm(x) -> float:
    return round(float(x) * 1e3, 4)


def reference_summary(case) -> dict:
    """The summary's statistics computed independently, with numpy on whole arrays (np.mean, argmax)."""
    pattern, dyn, robot, whole = case.pattern, case.dynamics, case.robot, case.whole
    t, flight = pattern.t, pattern.in_flight
    considered = ~flight & (dyn.force[:, 2] > case.min_force * dyn.mass * 9.81)
    tc, error = t[considered], dyn.zmp_error[considered]
    norm = np.linalg.norm(error, axis=1)
    k = int(np.argmax(norm))
    ratio = np.linalg.norm(dyn.force[considered, :2], axis=1) / dyn.force[considered, 2]
    mu = robot.config.friction
    desired, real = whole.desired_margin[considered], whole.real_margin[considered]
    transition = ~flight & ~considered
    out = {
        "considered_samples": int(considered.sum()),
        "zmp_error": {"max_mm": _mm(norm[k]), "rms_mm": _mm(np.sqrt(np.mean(norm**2))),
                      "max_x_mm": _mm(np.abs(error[:, 0]).max()), "max_y_mm": _mm(np.abs(error[:, 1]).max()),
                      "rms_x_mm": _mm(np.sqrt(np.mean(error[:, 0] ** 2))),
                      "rms_y_mm": _mm(np.sqrt(np.mean(error[:, 1] ** 2))), "t_max_s": float(tc[k])},
        "friction": {"mu": mu, "violations": int(np.sum(ratio > mu)),
                     "worst_ratio": round(float(ratio.max()), 6), "t_worst_s": float(tc[np.argmax(ratio)]),
                     "times_s": tc[ratio > mu][:MAX_LISTED_TIMES].tolist()},
        "support": {"desired_outside": int(np.sum(desired < 0)), "real_outside": int(np.sum(real < 0)),
                    "min_margin_mm": _mm(desired.min()), "t_min_margin_s": float(tc[np.argmin(desired)]),
                    "real_min_margin_mm": _mm(real.min())},
        "transitions": {"samples": int(transition.sum()), "times_s": t[transition][:MAX_LISTED_TIMES].tolist()},
        "flight": {"samples": int(flight.sum())},
    }
    if transition.any():
        out["transitions"]["max_mm"] = _mm(np.linalg.norm(np.nan_to_num(dyn.zmp_error[transition]), axis=1).max())
        out["transitions"]["max_moment_nm"] = round(float(np.linalg.norm(dyn.moment[transition, :2], axis=1).max()), 4)
    if flight.any():
        force = np.linalg.norm(dyn.force[flight], axis=1).max()
        out["flight"].update(max_force_n=round(float(force), 4), max_force_fraction=round(float(force) / dyn.weight, 6))
    if "zmp0_x" in pattern.columns:
        shift = np.linalg.norm(pattern.zmp[:, :2] - pattern.stack("zmp0_x", "zmp0_y"), axis=1)
        out["zmp_shift"] = {"max_mm": _mm(shift.max()), "rms_mm": _mm(np.sqrt(np.mean(shift**2)))}
    return out


def reference_joint_limits(robot, t, dyn, torques) -> dict:
    """numpy's ``joint_limits`` of the whole arrays: positions, velocities ``dyn.v`` and ``torques`` (N, nv)."""
    model = robot.model
    out = {"position_violations": 0, "velocity_violations": 0, "effort_violations": 0, "worst": []}
    worst, joints, ratios = {"velocity": [], "effort": []}, [], {}
    no_limit = {"velocity": [], "effort": []}
    for name in robot.actuated_joints:
        for kind in ("position", "velocity", "effort"):
            j = model.getJointId(name)
            iq, iv = model.idx_qs[j], model.idx_vs[j]
            if kind == "position":
                x, lower, upper = dyn.q[:, iq], model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            else:
                x, bound = (dyn.v[:, iv], model.velocityLimit[iv]) if kind == "velocity" else (torques[:, iv], model.effortLimit[iv])
                shown = np.round(np.abs(x), 6 if kind == "velocity" else 4)  # the peak at the report's resolution
                if not (np.isfinite(bound) and 0 < bound < 1e30):
                    no_limit[kind].append(name)
                    ratios.setdefault(name, {})[kind] = (float(shown.max()), None, None, float(t[np.argmax(shown)]))
                    continue
                bound = float(bound)  # a Python float: round() of an np.float64 rounds otherwise at a tie
                lower, upper = -bound, bound
                peak = float(shown.max())
                ratios.setdefault(name, {})[kind] = (peak, float(bound), peak / bound, float(t[np.argmax(shown)]))
                worst[kind].append((peak / bound, name, float(t[np.argmax(shown)])))
            over = np.maximum(lower - x, x - upper)
            if (over > 0).any():
                k = int(np.argmax(over))
                out[f"{kind}_violations"] += int(np.sum(over > 0))
                out["worst"].append({"joint": name, "kind": kind, "value": float(x[k]),
                                     "limit": float(lower if x[k] < lower else upper), "t_s": float(t[k])})
    for kind in ("effort", "velocity"):
        best = max(worst[kind], key=lambda w: w[0], default=(0.0, None, None))
        out[f"worst_{kind}_ratio"], out[f"worst_{kind}_joint"], out[f"t_worst_{kind}_s"] = round(best[0], 6), *best[1:]
        out[f"no_{kind}_limit"] = no_limit[kind]
    for name in robot.actuated_joints:
        (tau, effort, effort_ratio, t_tau), (vel, vlimit, vratio, t_vel) = ratios[name]["effort"], ratios[name]["velocity"]
        joints.append({"joint": name, "max_torque_nm": round(tau, 4), "effort_nm": effort,
                       "effort_ratio": None if effort_ratio is None else round(effort_ratio, 6), "t_max_torque_s": t_tau,
                       "max_velocity": round(vel, 6), "velocity_limit": vlimit,
                       "velocity_ratio": None if vratio is None else round(vratio, 6), "t_max_velocity_s": t_vel})
    out["joints"] = joints
    return out


def _subset(summary: dict, reference: dict) -> dict:
    return {key: ({k: summary[key][k] for k in value} if isinstance(value, dict) else summary[key])
            for key, value in reference.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_summary_is_numpys_on_the_whole_arrays(cases, name):
    case = cases[name]
    summary = accumulated(case, fixed_splits(len(case.pattern))["random 20"]).summary()
    reference = reference_summary(case)
    assert_summaries_close(_subset(summary, reference), reference)  # np.mean's sums round otherwise than exact sums
    assert summary["joint_limits"] == reference_joint_limits(case.robot, case.pattern.t, case.dynamics, case.torques)
    assert summary["samples"] == len(case.pattern)
    assert summary["duration_s"] == round(float(case.pattern.t[-1] - case.pattern.t[0]), 9)


@pytest.mark.slow
def test_joint_limits_are_listed_in_joint_order_with_the_first_of_tied_worst_values(cases):
    case = cases["arms"]
    t = case.pattern.t
    worst = accumulated(case, list(range(1, len(t)))).summary()["joint_limits"]["worst"]
    # r_elbow is beyond its limit first in time, yet listed last: the order is robot.actuated_joints'.
    order = [name for name in case.robot.actuated_joints if name in ("head_yaw", "l_elbow", "r_elbow")]
    assert [w["joint"] for w in worst if w["kind"] == "position"] == order
    head = next(w for w in worst if w["joint"] == "head_yaw" and w["kind"] == "position")
    assert head["value"] == 1.5 and head["limit"] == 1.2 and head["t_s"] == t[70]
    l_elbow = next(w for w in worst if w["joint"] == "l_elbow" and w["kind"] == "position")
    assert l_elbow["value"] == -3.0 and l_elbow["limit"] == -2.5 and l_elbow["t_s"] == t[40]


def test_ties_keep_the_first_sample(biped130, standing_pattern):
    """Standing still, every sample has the same error, ratio and margin: the first one is reported, as
    argmax on the whole does, not the first of the last block."""
    case = Case(biped130, standing_pattern)
    norm = np.linalg.norm(case.dynamics.zmp_error, axis=1)
    assert case.whole.considered.all() and np.all(norm == norm.max())  # really a tie
    assert np.all(case.whole.desired_margin == case.whole.desired_margin[0])
    summary = accumulated(case, [1, 2, 3, 50]).summary()
    t0 = float(standing_pattern.t[0])
    assert summary["zmp_error"]["t_max_s"] == summary["support"]["t_min_margin_s"] == t0
    assert summary["friction"]["t_worst_s"] == t0
    assert summary == case.whole.summary


# -- what the accumulator refuses, keeps and times ---------------------------------------
@pytest.mark.slow
def test_blocks_that_do_not_continue_the_pattern_are_refused(biped130, cases):
    case = cases["arms"]
    p, d = case.pattern, case.dynamics
    accumulator = ReportAccumulator(biped130)
    accumulator.add(p.rows(10, 20), d.rows(10, 20))
    with pytest.raises(ValueError, match="starting at t"):
        accumulator.add(p.rows(0, 10), d.rows(0, 10))
    with pytest.raises(ValueError, match="rows of"):
        accumulator.add(p.rows(20, 30), d.rows(20, 31))
    with pytest.raises(ValueError, match="columns"):
        accumulator.add(p.with_columns(x_extra=np.zeros(len(p))).rows(20, 30), d.rows(20, 30))
    accumulator.add(p.rows(20, 30), d.rows(20, 30))  # the refused blocks left nothing behind
    assert accumulator.samples == 20
    with pytest.raises(ValueError, match="no rows"):
        ReportAccumulator(biped130).summary()
    with pytest.raises(InputError, match="--min-force 1.5"):
        ReportAccumulator(biped130, min_force=1.5)


def test_report_checks_the_soles_even_with_the_dynamics_given(biped130, standing_pattern):
    n = len(standing_pattern)
    pitch = np.zeros(n)
    pitch[30:] = 0.2
    tilted = standing_pattern.with_columns(lfoot_pitch=pitch)
    with pytest.raises(PatternError) as error:
        report(tilted, biped130, dynamics=report(standing_pattern, biped130).dynamics)
    assert error.value.row == 31


@pytest.mark.slow
def test_the_accumulator_keeps_no_per_sample_arrays(cases):
    """State after 1-row blocks: numbers and at most MAX_LISTED_TIMES times per list, no array."""
    case = cases["walk slippery"]
    accumulator = accumulated(case, list(range(1, len(case.pattern))))
    seen, stack = set(), [v for k, v in vars(accumulator).items() if k != "robot"]
    while stack:
        value = stack.pop()
        if id(value) in seen:
            continue
        seen.add(id(value))
        assert not isinstance(value, np.ndarray) or value.ndim == 0, value
        if isinstance(value, (list, tuple)):
            assert len(value) <= max(MAX_LISTED_TIMES, len(case.pattern.columns))
            stack.extend(value)
        elif hasattr(value, "__slots__") or hasattr(value, "__dict__"):
            slots = getattr(type(value), "__slots__", ())
            stack.extend(getattr(value, s) for s in slots if hasattr(value, s))
            stack.extend(getattr(value, "__dict__", {}).values())


@pytest.mark.slow
def test_add_and_report_are_timed_as_report(cases):
    case = cases["arms"]
    with Timer() as timer:
        accumulated(case, [10, 20])
    assert timer.calls["report"] == 3
    with Timer() as timer:
        report(case.pattern, case.robot, dynamics=case.dynamics)
    assert timer.calls["report"] == 2  # report and its one add
    assert timer.exclusive["report"] <= timer.total


# -- ground at any height (issue 17) -------------------------------------------------
def lifted(pattern: GaitPattern, height: float) -> GaitPattern:
    """``pattern`` with everything ``height`` [m] higher (no ``zmp_z``: the ZMP follows the soles)."""
    return pattern.with_columns(**{c: pattern.columns[c] + height for c in ("body_z", "lfoot_z", "rfoot_z")})


@pytest.mark.slow
def test_a_walk_lifted_by_a_metre_reports_as_the_flat_one(biped130, walk_pattern):
    """The ground is where the soles are: the report JSON of the 4 km/h walk on a floor at z = 1 m is the flat
    walk's, max and RMS ZMP error within 0.01 mm (they come out equal to the report's 0.1 µm rounding)."""
    flat = report(walk_pattern, biped130).summary
    high = report(lifted(walk_pattern, 1.0), biped130).summary
    for key in ("max_mm", "rms_mm"):
        assert abs(high["zmp_error"][key] - flat["zmp_error"][key]) <= 0.01
    assert_summaries_close(high, flat)


@pytest.mark.slow
def test_a_stair_climb_made_from_the_flat_walk_is_accepted(biped130, walk_pattern):
    """Each footstep 8 cm above the one before, the body rising with the feet: a pattern gaitfix refused at its
    first raised step ("foot in contact but its sole is 80.0 mm off the ground") is reported."""
    from robots import stair_climb

    climb = stair_climb(walk_pattern, 0.08)
    assert climb.columns["lfoot_z"][-1] == pytest.approx(0.08 * 12)
    summary = report(climb, biped130).summary
    assert summary["considered_samples"] == len(climb)
    assert summary["zmp_error"]["max_mm"] > 0
