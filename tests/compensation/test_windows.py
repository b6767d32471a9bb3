"""Long patterns in windows: the same output and reports as the whole-pattern pipeline."""

import numpy as np
import pytest
from robots import PATTERNS
from tolerances import assert_summaries_close

from gaitfix.compensation import rest
from gaitfix.compensation.pipeline import compensate
from gaitfix.compensation.windows import compensate_windows
from gaitfix.errors import UnreachableError
from gaitfix.io import read_pattern
from gaitfix.numerics.chunks import chunk_bounds
from gaitfix.pattern.gait_pattern import GaitPattern
from gaitfix.reporting import report


def windowed(pattern, robot, window, **options):
    """The windowed run's output rows joined, their dynamics' q joined, and its result."""
    blocks, joints = [], []
    result = compensate_windows(pattern, robot, lambda rows, dynamics: (blocks.append(rows), joints.append(dynamics.q)),
                                window=window, **options)
    columns = {name: np.concatenate([b.columns[name] for b in blocks]) for name in blocks[0].columns}
    return columns, np.concatenate(joints), result


def largest_difference(columns: dict, pattern) -> dict:
    return {name: float(np.max(np.abs(columns[name] - pattern.columns[name]))) for name in pattern.columns}


def test_windows_cover_the_samples_once():
    assert chunk_bounds(10, 4) == [(0, 4), (4, 8), (8, 10)]
    assert chunk_bounds(8, 4) == [(0, 4), (4, 8)]
    assert chunk_bounds(3, 4) == [(0, 3)]


@pytest.fixture(scope="module")
def whole(biped130, walk_pattern):
    return compensate(walk_pattern, biped130)


@pytest.mark.slow
@pytest.mark.parametrize("window", [300, 1024, 1786])  # 1786: a last window of one row
def test_windowed_walk_is_the_whole_walk(biped130, walk_pattern, whole, window):
    """Windows much shorter than the walk (several steps cut mid-stance) give the whole run's output:
    every column within rounding, the same rest kept, the same stage reports (to one unit of their rounding:
    they summarise columns that agree to rounding only)."""
    columns, q, result = windowed(walk_pattern, biped130, window)
    assert list(columns) == list(whole.pattern.columns)
    assert len(columns["t"]) == len(whole.pattern)
    differences = largest_difference(columns, whole.pattern)
    assert max(differences.values()) < 1e-9, differences
    assert np.max(np.abs(q - whole.output.dynamics.q)) < 1e-12
    assert result.padded_s == whole.padded_s
    assert_summaries_close(result.summary()["stages"], whole.summary()["stages"])


@pytest.mark.slow
def test_windowed_running_is_the_whole_run(biped130):
    """With flight phases (a window edge in the air) and a longer rest."""
    running = read_pattern(PATTERNS / "biped130_run_6kmh.csv")
    expected = compensate(running, biped130)
    columns, _, result = windowed(running, biped130, 700)
    assert max(largest_difference(columns, expected.pattern).values()) < 1e-8
    assert result.padded_s == expected.padded_s
    got, want = result.summary()["output"], expected.summary()["output"]
    times = got["support"].pop("t_min_margin_s"), want["support"].pop("t_min_margin_s")
    assert_summaries_close(got, want)
    # The limiter holds the ZMP on the shrunk polygon's edge at several samples: the least margin is a
    # plateau whose samples agree to rounding, so either run may name another of them. Each time named
    # is a time of the least margin in both outputs.
    for pattern in (expected.pattern, GaitPattern.from_columns(columns)):
        samples = report(pattern, biped130)
        least = np.nanmin(samples.desired_margin[samples.considered])
        for t in times:
            (k,) = np.flatnonzero(np.abs(pattern.t - t) < 1e-9)
            assert samples.considered[k] and samples.desired_margin[k] <= least + 1e-9, (t, least)


@pytest.mark.slow
def test_a_short_rest_gives_the_samples_of_the_long_one(biped130, walk_pattern, whole, monkeypatch):
    """The stages are causal: the output with the first rest tried is the output with only MAX_PAD tried,
    to rounding (the stages then run over arrays of another length: 1e-9, as the windows above)."""
    assert whole.padded_s <= rest.REST_TRIES[0]  # the short try is the one kept here
    monkeypatch.setattr(rest, "REST_TRIES", (rest.MAX_PAD,))
    long = compensate(walk_pattern, biped130)
    assert long.padded_s == whole.padded_s
    assert max(largest_difference(dict(long.pattern.columns), whole.pattern).values()) < 1e-9



@pytest.mark.slow
def test_an_error_in_a_later_window_names_the_file_row(biped130, walk_pattern):
    """A foot out of reach at row 1501 (of 1787) is named as row 1501 when the walk runs in windows,
    with the repeated samples solved once (the body raised over a stretch of equal rows)."""
    body_z = walk_pattern.columns["body_z"].copy()
    body_z[1500:1520] += 0.3  # far beyond the straight legs
    raised = walk_pattern.with_columns(body_z=body_z)
    with pytest.raises(UnreachableError) as info:
        compensate_windows(raised, biped130, lambda rows, dynamics: None, window=400)
    assert info.value.row == 1501 and "row 1501" in str(info.value)
    assert info.value.t == pytest.approx(walk_pattern.t[1500])


def laps(walk, count: int):
    """``count`` copies of the straight walk end to end (it starts and ends standing), centred on the origin."""
    from gaitfix.pattern.gait_pattern import GaitPattern

    names = [f"{prefix}_x" for prefix in ("zmp", "body", "lfoot", "rfoot")]
    length = walk.columns["body_x"][-1] - walk.columns["body_x"][0]
    parts = [{k: (v + lap * length if k in names else v)[1 if lap else 0:] for k, v in walk.columns.items()}
             for lap in range(count)]
    columns = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    centre = 0.5 * (columns["body_x"].min() + columns["body_x"].max())
    for name in names:
        columns[name] = columns[name] - centre
    columns["t"] = np.arange(len(columns["t"])) * walk.dt
    return GaitPattern.from_columns(columns, "laps")


def traced_peak(pattern, robot) -> float:
    """Peak of the memory numpy and Python allocate [MB] while the pattern runs in 600-row windows."""
    import tracemalloc

    tracemalloc.start()
    try:
        compensate_windows(pattern, robot, lambda rows, dynamics: None, window=600)
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_memory_does_not_grow_with_the_length(biped130, walk_pattern):
    """Windows bound the memory: three walks need no more working memory than one (the input aside)."""
    one, three = traced_peak(walk_pattern, biped130), traced_peak(laps(walk_pattern, 3), biped130)
    assert three < 1.25 * one, (one, three)


@pytest.mark.slow
def test_the_head_of_the_run_without_the_knee_stage_is_the_whole_runs(biped130, walk_pattern):
    """auto's head (heads.head_shift): the run without the knee stage on the rows up to 64 after a given
    peak gives those rows' shifts as the whole run does (causal stages; to rounding); the decision on the
    sample walk is taken on that head, and the whole run without the knee stage shifts at least as far."""
    from gaitfix.compensation.heads import HEAD_BEYOND, head_shift, output_shift
    from gaitfix.compensation.identify import identify
    from gaitfix.compensation.options import Options
    from gaitfix.compensation.steps import MARGIN, Setup

    off = compensate(walk_pattern, biped130, knee=False)
    whole = output_shift(off.pattern)
    peak = 300
    setup = Setup(biped130, identify(biped130), Options())
    (largest, rms), rows = head_shift(setup, walk_pattern, np.eye(1, len(walk_pattern), peak)[0])
    assert rows == peak + HEAD_BEYOND
    assert largest == pytest.approx(np.max(whole[:rows]) * 1e3, abs=1e-9)
    assert rms == pytest.approx(np.sqrt(np.mean(whole[:rows] ** 2)) * 1e3, abs=1e-9)
    _, rows = head_shift(setup, walk_pattern, np.eye(1, len(walk_pattern), len(walk_pattern) - 1)[0])
    assert rows == len(walk_pattern) // 2 - MARGIN  # the head runs at most half the pattern
    auto = compensate(walk_pattern, biped130).knee["auto"]
    if "shift_off_rows" in auto:
        assert auto["shift_knee_mm"][0] <= auto["shift_off_mm"][0] <= off.summary()["output"]["zmp_shift"]["max_mm"]
