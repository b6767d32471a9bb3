"""The pipeline's input stage, computed once for the candidates of an ``auto`` knee choice
(gaitfix.compensation.input_stage)."""

from __future__ import annotations

import numpy as np
import pytest

from gaitfix.compensation import input_stage
from gaitfix.compensation.input_stage import InputStage, shared


def test_within_shared_the_same_rows_give_the_same_stage(biped130, walk_pattern):
    head = walk_pattern.rows(0, 200)
    with shared():
        first = input_stage.input_stage(biped130, head, 0.005)
        again = input_stage.input_stage(biped130, walk_pattern.rows(0, 200), 0.005)  # another object, same rows
        other = input_stage.input_stage(biped130, walk_pattern.rows(1, 201), 0.005)
        wider = input_stage.input_stage(biped130, head, 0.01)
    assert again is first and other is not first and wider is not first
    outside = input_stage.input_stage(biped130, head, 0.005)
    assert outside is not first
    np.testing.assert_array_equal(outside.dynamics.moment, first.dynamics.moment)
    assert [p is None for p in outside.polygons] == [p is None for p in first.polygons]


def test_nested_shared_keeps_the_outer_memo(biped130, walk_pattern):
    head = walk_pattern.rows(0, 100)
    with shared():
        first = input_stage.input_stage(biped130, head, 0.005)
        with shared():
            assert input_stage.input_stage(biped130, head, 0.005) is first
        assert input_stage.input_stage(biped130, head, 0.005) is first


@pytest.mark.slow
def test_auto_evaluates_the_input_once(biped130, walk_pattern, monkeypatch):
    """Both candidates of ``auto`` (with and without the knee stage) run the same padded input: its
    support, polygons and detailed-model dynamics are computed once, and the result is the one each
    candidate gives alone (the head that can spare the second run is off here: it runs other rows)."""
    from gaitfix.compensation import pipeline
    from gaitfix.compensation.pipeline import compensate

    monkeypatch.setattr(pipeline, "head_shift", lambda *args: None)
    made = []
    monkeypatch.setattr(input_stage, "InputStage", lambda *args: made.append(args) or InputStage(*args))
    result = compensate(walk_pattern, biped130)
    assert len(made) == 1
    assert result.knee["pattern_model"] == "auto" and "auto" in result.knee
    alone = compensate(walk_pattern, biped130, knee=result.knee["reference"] == "telescopic" and "telescopic")
    assert len(made) == 2
    np.testing.assert_array_equal(result.pattern.zmp, alone.pattern.zmp)
