"""Issue 4 on the 6 km/h run: without the knee stage the models run away (the paper's Fig. 15),
with it they stay bounded and the output meets the stance, friction and flight targets."""

import numpy as np
import pytest
from robots import PATTERNS

from gaitfix.compensation.pipeline import compensate
from gaitfix.errors import DivergenceError
from gaitfix.io import read_pattern
from gaitfix.reporting import report

RUN = PATTERNS / "biped130_run_6kmh.csv"


@pytest.fixture(scope="module")
def run_pattern():
    return read_pattern(RUN)


@pytest.fixture(scope="module")
def run_with_knee(biped130, run_pattern):
    return compensate(run_pattern, biped130)


def test_without_knee_compensation_the_models_run_away(biped130, run_pattern):
    with pytest.raises(DivergenceError) as info:
        compensate(run_pattern, biped130, knee=False)
    error = info.value
    assert error.stage in ("ff", "fb") and ("pendulum" in error.quantity or "flywheel" in error.quantity)
    assert error.summary["diverged"]["t_s"] == error.t  # the report up to that time exists


@pytest.mark.slow
def test_with_knee_compensation_they_stay_bounded_and_end_at_rest(biped130, run_with_knee):
    config = biped130.config.compensation
    pendulum, flywheel = run_with_knee.final.excursion()
    assert pendulum < 0.5 * config.max_pendulum and flywheel < 0.5 * config.max_flywheel
    out = run_with_knee.pattern
    for name in ("pend_x", "pend_y", "wheel_pitch", "wheel_roll"):
        assert abs(out.columns[name][-1]) < 1e-4


@pytest.mark.slow
def test_run_meets_the_stance_friction_and_flight_targets(biped130, run_with_knee):
    summary = report(run_with_knee.pattern, biped130, min_force=0.3).summary
    assert summary["zmp_error"]["max_mm"] <= 10.0
    assert summary["friction"]["violations"] == 0
    assert summary["flight"]["samples"] > 100
    assert summary["flight"]["max_force_fraction"] < 0.02
    assert summary["transitions"]["samples"] > 0  # touchdowns and lift-offs, reported apart
    assert summary["support"]["desired_outside"] == 0


@pytest.mark.slow
def test_knee_stage_removes_the_vertical_force_in_flight(biped130, run_with_knee, run_pattern):
    """The uncompensated run needs a vertical force in flight (the legs' motion moves the CoM);
    the knee stage holds the CoM height to the pattern's body height, so flight is ballistic."""
    before = report(run_pattern, biped130).dynamics
    after = run_with_knee.stages["knee"].report.dynamics
    flight = run_pattern.in_flight
    assert np.abs(before.force[flight, 2]).max() > 0.1 * before.weight
    assert np.abs(after.force[: len(flight)][flight, 2]).max() < 1e-3 * after.weight
