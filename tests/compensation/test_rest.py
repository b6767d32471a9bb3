"""The rest after the input (rest.run_with_rest, run.rest_runner): a longer rest continues the
run instead of running the pipeline again, with the output the run from row 0 gives."""

import types

import numpy as np
import pytest
from click.testing import CliRunner
from robots import BIPED130, PATTERNS, copy_biped130

from gaitfix.cli import cli
from gaitfix.compensation import pipeline, rest, run, windows
from gaitfix.compensation.apply import Modification
from gaitfix.compensation.identify import identify
from gaitfix.compensation.options import Options
from gaitfix.compensation.pipeline import compensate
from gaitfix.compensation.rest import BEYOND, MAX_PAD, REST_TRIES, at_rest, rest_needed, run_with_rest, trimmed
from gaitfix.compensation.run import run_stages
from gaitfix.compensation.steps import MARGIN, Setup
from gaitfix.errors import DivergenceError
from gaitfix.io import read_pattern
from gaitfix.model import load_robot
from gaitfix.reporting.table import padding_note

SLOW_PID = "\n[compensation]\npendulum_integral = {}\n"
"""Config text appended to biped130's: a slower integral pole, so that the models need more rest."""


def slow_robot(folder, integral: float):
    """biped130 with the pendulum stabiliser's integral pole at ``integral`` [rad/s] (1.5 by default)."""
    return load_robot(copy_biped130(folder, config_text=BIPED130.read_text() + SLOW_PID.format(integral)))


def rerun(pattern, robot) -> tuple[dict, float]:
    """The rest as it was before issue 14: the whole pipeline run from row 0 again with each rest of
    REST_TRIES in turn (and BEYOND samples more) until the models are at rest within one."""
    models, n, dt = identify(robot), len(pattern), pattern.dt
    for rest in REST_TRIES:
        rows = int(round(rest / dt)) + BEYOND
        stages, _ = run_stages(Setup(robot, models, Options()), pattern.padded(rows * dt), knee=True)
        kept = rest_needed(list(stages.values())[-1].modification, dt, n, rest)
        if kept is not None:
            break
    else:
        kept = rest
    return trimmed(robot, stages, n + int(round(kept / dt))), kept


@pytest.fixture(scope="module")
def cases(biped130, walk_pattern, tmp_path_factory) -> dict:
    """Name to (robot, pattern): the walk (at rest within 3 s), the 6 km/h run (5 s), the walk with a
    slower integral pole (5.5 s) and with a much slower one (never at rest within MAX_PAD)."""
    running = read_pattern(PATTERNS / "biped130_run_6kmh.csv")
    return {"walk": (biped130, walk_pattern), "run": (biped130, running),
            "slow": (slow_robot(tmp_path_factory.mktemp("slow"), 0.8), walk_pattern),
            "never": (slow_robot(tmp_path_factory.mktemp("never"), 0.3), walk_pattern)}


RESTS = {"walk": 3.0, "run": 5.0, "slow": 5.5, "never": MAX_PAD}
"""The rest each case keeps [s] (measured with the pipeline run again from row 0)."""


@pytest.mark.slow
@pytest.mark.parametrize("name", list(RESTS))
def test_the_continued_rest_gives_the_output_of_a_run_from_row_0(cases, name):
    """Every case, whether 3 s of rest sufficed or not: the same rest kept, every output column and
    every stage's modification within 1e-9 of the pipeline run again with the longer rest (the rows
    after the continuation's seam differ in their last bits: a run's time step depends on its length)."""
    robot, pattern = cases[name]
    result = compensate(pattern, robot)
    expected, kept = rerun(pattern, robot)
    assert result.padded_s == kept == RESTS[name]
    assert list(result.stages) == list(expected)
    for stage, want in expected.items():
        got = result.stages[stage]
        assert list(got.pattern.columns) == list(want.pattern.columns)
        for column, values in want.pattern.columns.items():
            assert np.max(np.abs(got.pattern.columns[column] - values)) < 1e-9, (stage, column)
        for part in ("pendulum", "flywheel", "moment", "force"):
            assert np.max(np.abs(getattr(got.modification, part) - getattr(want.modification, part))) < 1e-9
        assert got.report.max_error_mm == pytest.approx(want.report.max_error_mm, abs=1e-6)
    assert np.max(np.abs(result.output.dynamics.q - expected["fb"].dynamics.q)) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", ["run", "slow"])
def test_a_longer_rest_ends_at_rest_within_max_pad(cases, name):
    """More than 3 s needed: the output ends with the models at rest, its rest is the first multiple of
    PAD_RESOLUTION at rest (not at rest half a second before) and at most MAX_PAD."""
    robot, pattern = cases[name]
    result = compensate(pattern, robot)
    dt, n = pattern.dt, len(pattern)
    assert REST_TRIES[0] < result.padded_s <= MAX_PAD
    assert len(result.pattern) == n + round(result.padded_s / dt)
    assert at_rest(result.final.modification, dt)
    earlier = n + round((result.padded_s - rest.PAD_RESOLUTION) / dt)
    assert not at_rest(result.final.modification.rows(earlier - 2, earlier), dt)


@pytest.mark.slow
def test_never_at_rest_keeps_max_pad_as_before(cases):
    """Not at rest within MAX_PAD (a PID integral pole at 0.3 rad/s): as before issue 14, the whole
    MAX_PAD of rest is kept and the models are still moving at the output's end (exit 0)."""
    robot, pattern = cases["never"]
    result = compensate(pattern, robot)
    assert result.padded_s == MAX_PAD
    assert len(result.pattern) == len(pattern) + round(MAX_PAD / pattern.dt)
    assert not at_rest(result.final.modification, pattern.dt)
    assert result.at_rest is False and result.summary()["at_rest"] is False
    assert padding_note(result.summary()) == (
        "(the input was padded with 6 s of rest, the most gaitfix adds; the compensation models were still "
        "moving at its end)")


@pytest.mark.slow
def test_a_rest_that_suffices_says_so(cases):
    """The models at rest at the output's end: the JSON says so, and the table's note as before."""
    robot, pattern = cases["slow"]
    result = compensate(pattern, robot)
    assert result.at_rest is True and result.summary()["at_rest"] is True
    assert padding_note(result.summary()) == (
        f"(the input was padded with {result.padded_s:g} s of rest so that the compensation models end at rest)")


def rows_run(monkeypatch) -> list[int]:
    """The number of rows of every run of the stages made from now on."""
    lengths = []

    def counted(setup, pattern, *args, **options):
        lengths.append(len(pattern))
        return run_stages(setup, pattern, *args, **options)

    monkeypatch.setattr(pipeline, "run_stages", counted)
    monkeypatch.setattr(run, "run_stages", counted)
    return lengths


@pytest.mark.slow
@pytest.mark.parametrize("windowed", [False, True])
def test_a_longer_rest_runs_the_input_once(cases, monkeypatch, windowed):
    """The 5.5 s case: the input's rows are run once; the rest beyond the first 3 s continues that run
    (MARGIN rows before its end and on), where it used to run the whole pipeline again with 6 s."""
    robot, pattern = cases["slow"]
    lengths = rows_run(monkeypatch)
    if windowed:  # the knee stage declared: auto would run each candidate (knee_choice)
        windows.compensate_windows(pattern, robot, lambda rows, dynamics: None, knee="telescopic")
    else:
        compensate(pattern, robot, knee="telescopic")
    dt, n = pattern.dt, len(pattern)
    first, rest = round(REST_TRIES[0] / dt) + BEYOND, round(MAX_PAD / dt) + BEYOND
    assert lengths == [n + first, rest - first + 2 * MARGIN]


@pytest.mark.slow
def test_the_shortest_rest_is_run_from_row_0_only(biped130, walk_pattern, monkeypatch):
    """At rest within 3 s: one run, as before."""
    lengths = rows_run(monkeypatch)
    compensate(walk_pattern, biped130, knee="telescopic")  # declared: auto would run each candidate
    assert lengths == [len(walk_pattern) + round(REST_TRIES[0] / walk_pattern.dt) + BEYOND]


@pytest.mark.slow
def test_auto_runs_each_candidate_once(biped130, walk_pattern, monkeypatch):
    """The default knee choice (auto) runs the pipeline with the knee stage once with its rest, then the run
    without it either on a head of at most half the input (no rest: knee_choice's head) or once with its rest."""
    lengths = rows_run(monkeypatch)
    result = compensate(walk_pattern, biped130)
    whole = len(walk_pattern) + round(REST_TRIES[0] / walk_pattern.dt) + BEYOND
    assert lengths[0] == whole and len(lengths) == 2
    head = result.knee["auto"].get("shift_off_rows")
    assert lengths[1] == (whole if head is None else head + MARGIN)
    assert head is None or lengths[1] <= len(walk_pattern) // 2


def test_a_divergence_in_a_continuation_is_raised_by_a_run_from_row_0():
    """A continuation that diverges is not reported from its own rows: the run from row 0 to that
    rest is made, and what it raises (the whole run's report of the divergence) goes up."""
    calls = []
    ones = np.ones((400, 2))  # the models far from rest
    moving = {"fb": types.SimpleNamespace(modification=Modification(ones, ones, ones, ones))}

    def run(stop, snapshot, after=None):
        calls.append((stop, snapshot, after))
        if len(calls) == 1:
            return moving, "carry"
        raise DivergenceError("continued" if after else "from row 0", 1.0, "fb", "pendulum")

    with pytest.raises(DivergenceError, match="from row 0"):
        run_with_rest(run, 100, 0.01, None, (2.0, 3.0))
    margin = MARGIN
    assert calls == [(304, 304 - margin, None), (404, 404 - margin, (304 - margin, "carry")),
                     (404, 404 - margin, None)]


@pytest.mark.slow
def test_the_table_names_the_rest_kept(tmp_path):
    """`gaitfix compensate` (in windows) on the 5.5 s case: its table's note and its output say 5.5 s."""
    config = copy_biped130(tmp_path, config_text=BIPED130.read_text() + SLOW_PID.format(0.8))
    output = tmp_path / "out.csv"
    walk = PATTERNS / "biped130_walk_4kmh.csv"
    result = CliRunner().invoke(cli, ["compensate", str(walk), "--robot", str(config), "-o", str(output)])
    assert result.exit_code == 0, result.output
    assert "(the input was padded with 5.5 s of rest so that the compensation models end at rest)" in result.output
    assert len(read_pattern(output)) == len(read_pattern(walk)) + round(5.5 / read_pattern(walk).dt)
