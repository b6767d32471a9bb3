"""stream_report: ``gaitfix report`` window by window has the whole-pattern report's JSON, bit for bit,
in memory that does not grow with the pattern's length (beyond its columns)."""

import tracemalloc

import numpy as np
import pytest
from robots import PATTERNS

from gaitfix.compensation.pipeline import compensate, output_pattern
from gaitfix.io import read_pattern
from gaitfix.kinematics.trajectory import joint_trajectory, still_entries
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting import stream
from gaitfix.reporting.metrics import report
from gaitfix.reporting.stream import WINDOW, stream_report
from tests.reporting.test_metrics import arm_violations


def there_and_back(pattern: GaitPattern, laps: int) -> GaitPattern:
    """``laps`` laps of a walk that starts and ends standing: the walk, then the walk played backwards
    (walking back to its start), and so on; the positions stay within the walk's own range."""
    parts = [{name: (v if lap % 2 == 0 else v[::-1])[0 if lap == 0 else 1:] for name, v in pattern.columns.items()}
             for lap in range(laps)]
    columns = {name: np.concatenate([part[name] for part in parts]) for name in pattern.columns}
    columns["t"] = pattern.t[0] + np.arange(len(columns["t"])) * pattern.dt
    return GaitPattern.from_columns(columns, f"{laps} laps of {pattern.source}")


@pytest.mark.slow
@pytest.mark.parametrize("window", [WINDOW, 500, 37])
@pytest.mark.parametrize("name", ["biped130_walk_4kmh.csv", "biped130_walk_2kmh.csv", "biped130_run_6kmh.csv"])
def test_the_samples_stream_to_the_whole_report(biped130, name, window):
    """Exactly the whole-pattern report's JSON object, for windows of any size (37 rows: a step cut in 4-9)."""
    pattern = read_pattern(PATTERNS / name)
    assert stream_report(pattern, biped130, window=window).summary == report(pattern, biped130).summary


@pytest.fixture(scope="module")
def laps(walk_pattern):
    return there_and_back(walk_pattern, 3)


@pytest.mark.slow
@pytest.mark.parametrize("window", [WINDOW, 1000])
def test_a_pattern_of_several_windows_streams_to_the_whole_report(biped130, laps, window):
    assert len(laps) > WINDOW + 1000  # two default windows, six of 1000 rows
    assert stream_report(laps, biped130, window=window).summary == report(laps, biped130).summary


@pytest.mark.slow
def test_a_compensated_pattern_with_joint_columns_streams_to_the_whole_report(biped130, walk_pattern):
    """zmp0_* (the ZMP shift), mdfd_*, and q_<joint> columns for every joint (the legs' IK starts there,
    the arms' columns are constant: locked)."""
    result = compensate(walk_pattern, biped130)
    out = output_pattern(result, biped130, joints=True)
    assert "zmp0_x" in out.columns and "q_l_elbow" in out.columns
    whole = report(out, biped130, min_force=0.3).summary
    assert whole["zmp_shift"]["rms_mm"] > 0
    assert stream_report(out, biped130, min_force=0.3, window=700).summary == whole


def test_joints_the_legs_hold_still_over_the_whole_pattern_are_locked_as_the_whole_locks_them(biped130, monkeypatch):
    """Standing with moving arms: the columns do not say the legs are still (the arms move), the IK does;
    the whole locks the legs, so the windows run again locking them (the summary is the whole's)."""
    pattern = arm_violations(biped130)
    q = joint_trajectory(biped130, pattern)
    legs = np.concatenate([leg.idx_q for leg in biped130.legs.values()])
    assert np.all(q[:, legs] == q[0, legs]) and not still_entries(biped130, pattern)[legs].any()
    passes = []
    windows = stream._windows
    monkeypatch.setattr(stream, "_windows", lambda *args: passes.append(args[-1]) or windows(*args))
    assert stream_report(pattern, biped130, window=30).summary == report(pattern, biped130).summary
    assert len(passes) == 2 and passes[1][legs].all()
    passes.clear()
    stream_report(read_pattern(PATTERNS / "biped130_walk_4kmh.csv"), biped130)
    assert len(passes) == 1  # a walk moves its legs: one pass


def test_still_entries_of_a_pattern_standing_still_are_every_entry(biped130, standing_pattern):
    assert still_entries(biped130, standing_pattern).all()


def _peak(function) -> int:
    """The peak of the memory numpy and Python allocate during ``function()`` [B] (tracemalloc)."""
    tracemalloc.start()
    try:
        function()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_memory_does_not_grow_with_the_length(biped130, walk_pattern):
    """The peak allocation of a report of 4 N rows exceeds that of N rows by less than the 3 N rows of
    input columns it has more (it holds one window's arrays, not the samples'); the whole-pattern
    report's grows by more than 1 kB per row (the measure sees growth)."""
    short, long = there_and_back(walk_pattern, 1), there_and_back(walk_pattern, 4)
    columns = 8 * len(walk_pattern.columns) * (len(long) - len(short))
    window = 400
    stream_report(short, biped130, window=window)  # caches (models, IK stacks) made before measuring
    grown = _peak(lambda: stream_report(long, biped130, window=window)) - _peak(
        lambda: stream_report(short, biped130, window=window))
    assert grown < columns, (grown, columns)
    whole = _peak(lambda: report(long, biped130)) - _peak(lambda: report(short, biped130))
    assert whole > 1000 * (len(long) - len(short)), whole


def test_an_unreachable_foot_is_reported_at_its_row_as_by_the_whole_report(biped130, walk_pattern):
    from gaitfix.errors import UnreachableError

    x = walk_pattern.columns["lfoot_x"].copy()
    x[1500:1510] += 2.0
    far = walk_pattern.with_columns(lfoot_x=x)
    with pytest.raises(UnreachableError) as whole:
        report(far, biped130)
    with pytest.raises(UnreachableError) as streamed:
        stream_report(far, biped130, window=500)
    assert str(streamed.value) == str(whole.value) and "row 1501" in str(whole.value)
