"""The compiled loop (``gaitfix/compensation/loop/_loop.c``) against its Python reference
(``gaitfix/compensation/loop/reference.py``): per quantity to tolerances.LOOP_RTOL (1e-12 of its
largest magnitude), LIMITER_RTOL where FF-3's 2-D limiter binds.

``test_feedforward.py`` runs every loop test on both (its ``engine`` fixture); here: the limiter
case by case on its boundaries, random polygons and states (hypothesis), where and why the compiled
loop stops (the errors, raised without the reference), the variants' codes, the polygon table, and a
whole compensation.
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import (
    LIMITER_ATOL,
    LIMITER_RTOL,
    LOOP_ATOL,
    LOOP_RTOL,
    assert_loop_close,
    assert_patterns_close,
    assert_states_close,
)

from gaitfix.compensation.identify import CompensationModels, PlaneModel
from gaitfix.compensation.loop import compiled as compiled_loop
from gaitfix.compensation.loop.feedforward import LoopInputs, LoopState, run_loop
from gaitfix.compensation.loop.limits import PreparedPolygon, polygon_table
from gaitfix.compensation.loop.models import PlaneState
from gaitfix.errors import DivergenceError
from tests.compensation.loop.test_feedforward import CONFIG, MODELS, limiter_cases, loop_cases, square
from tests.geometry.test_nearest import polygons

pytestmark = pytest.mark.skipif(compiled_loop._loop is None,
                                reason="the C extension (gaitfix/compensation/loop/_loop.c) was not built")
FIELDS = ("pendulum", "flywheel", "moment", "force")


def both(inputs, models=MODELS, config=CONFIG, variant="ff3", **options):
    """``run_loop`` on the Python reference and on the compiled loop."""
    results = []
    for enabled in (False, True):
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(compiled_loop, "ENABLED", enabled)
            results.append(run_loop(inputs, models, config, variant, **options))
    return results


def assert_same(python, compiled, limiter=False):
    """The compiled loop's results against the reference's, per quantity to tolerances.LOOP_RTOL and LOOP_ATOL
    (``limiter``: where FF-3's 2-D limiter binds, to LIMITER_RTOL and LIMITER_ATOL)."""
    rtol, atol = (LIMITER_RTOL, LIMITER_ATOL) if limiter else (LOOP_RTOL, LOOP_ATOL)
    for name in FIELDS:
        assert_loop_close(getattr(compiled, name), getattr(python, name), err_msg=name, rtol=rtol, atol=atol)
    if python.state is not None:
        assert_states_close(compiled.state, python.state, rtol=rtol, atol=atol)
    assert (compiled.state is None) == (python.state is None)


def test_the_compiled_loop_runs(monkeypatch):
    """Not the reference under another name: the compiled run touches neither it nor the Python limiter."""
    from gaitfix.compensation.loop import feedforward, variants
    monkeypatch.setattr(compiled_loop, "ENABLED", True)
    monkeypatch.setattr(feedforward, "run_reference", None)
    monkeypatch.setattr(variants, "limit_support", None)  # FF-3's limit would call it
    result = run_loop(loop_cases()["binding"], MODELS, CONFIG, "ff3")
    assert np.abs(result.force).max() > 0.0


def test_variant_codes_are_the_types():
    """A variant's branch in C is its type's code: every variant has one, none shared."""
    from gaitfix.compensation.loop.feedforward import VARIANTS
    from gaitfix.compensation.loop.variants import VARIANTS as TYPES
    assert compiled_loop.VARIANT_CODES == {name: variant.code for name, variant in TYPES.items()}
    assert list(compiled_loop.VARIANT_CODES) == list(VARIANTS) == ["ff1", "ff2", "ff3"]
    assert len(set(compiled_loop.VARIANT_CODES.values())) == len(VARIANTS)


@pytest.mark.slow
def test_limiter_case_by_case():
    """FF-3's limits at one sample, on every boundary :func:`limiter_cases` builds: from rest the loop's
    first sample asks F = F_full − M_err / h and M = M_base, so the inputs set what the limiter gets."""
    rng = np.random.default_rng(5)
    for i, (f, m, h, fz, mu_fz, zmp, polygon) in enumerate(limiter_cases(rng, 1500)):
        plane = [PlaneModel(m_p=40.0, h=value, I=2.0, C=-0.14) for value in h]
        if min(h) == 0.0:
            continue  # a pendulum height of 0 divides F by zero before the limiter (Eq. 7)
        models = CompensationModels(sagittal=plane[0], lateral=plane[1], provenance={})
        inputs = LoopInputs(t=np.array([0.0, 0.005]), fz=np.full(2, fz), force=np.array([f, f]),
                            moment_error=np.zeros((2, 2)), moment_base=np.array([m, m]), zmp=np.array([zmp, zmp]),
                            polygons=[polygon] * 2, mass=50.0, friction=mu_fz / fz)
        python, compiled = both(inputs, models)
        assert_same(python, compiled, limiter=True)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_the_2d_limiter_on_soles_hulls_and_degenerate_polygons(data):
    """The 2-D limiter's geometry (nearest points, bisection, clipping) on the polygons test_nearest draws
    (yawed soles, two-foot hulls, shrunk and rounded edges, segments, points), asked ZMPs and forces around
    them: the compiled loop's floats are the reference's (to tolerances.LIMITER_RTOL: assert_same)."""
    polygon = data.draw(polygons())
    fz = data.draw(st.floats(50.0, 1500.0))
    centre = polygon.mean(axis=0)
    asked = centre + [data.draw(st.floats(-0.3, 0.3)), data.draw(st.floats(-0.3, 0.3))]
    zmp = centre + [data.draw(st.floats(-0.05, 0.05)), data.draw(st.floats(-0.05, 0.05))]
    f = [data.draw(st.floats(-600.0, 600.0)) for _ in range(2)]
    m = ((zmp - asked) * fz).tolist()
    h = [data.draw(st.sampled_from([0.6, 0.8, 1.1])) for _ in range(2)]
    plane = [PlaneModel(m_p=40.0, h=value, I=2.0, C=-0.14) for value in h]
    models = CompensationModels(sagittal=plane[0], lateral=plane[1], provenance={})
    n = 3
    inputs = LoopInputs(t=np.arange(n) / 200.0, fz=np.full(n, fz), force=np.array([f] * n),
                        moment_error=np.zeros((n, 2)), moment_base=np.array([m] * n), zmp=np.array([zmp] * n),
                        polygons=[polygon] * n, mass=50.0, friction=data.draw(st.floats(0.05, 1.0)))
    python, compiled = both(inputs, models)
    assert_same(python, compiled, limiter=True)


polygon_points = st.lists(st.tuples(st.integers(-8, 8), st.integers(-8, 8)), min_size=1, max_size=7)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(points=st.lists(polygon_points, min_size=1, max_size=4), seed=st.integers(0, 2**32 - 1),
       variant=st.sampled_from(["ff1", "ff2", "ff3"]), flight=st.booleans(), snapshot=st.integers(0, 80))
def test_random_polygons_and_states(points, seed, variant, flight, snapshot):
    """Polygons on a 1/64 m grid (chords through vertices, degenerate ones of one or two points), some
    samples in flight, a moving start state: the same floats (assert_same)."""
    rng = np.random.default_rng(seed)
    polygons = [np.array(p, dtype=float) / 64.0 for p in points]
    n = 80
    chosen = [polygons[int(rng.integers(len(polygons)))] for _ in range(n)]
    if flight:
        chosen[30:45] = [None] * 15
    scale = np.array([150.0, 60.0])
    inputs = LoopInputs(t=np.arange(n) / 200.0, fz=rng.uniform(-50.0, 900.0, n),
                        force=rng.normal(size=(n, 2)) * scale, moment_error=rng.normal(size=(n, 2)) * 20.0,
                        moment_base=rng.normal(size=(n, 2)) * 5.0,
                        zmp=np.round(rng.normal(size=(n, 2)) * 64.0) / 2048.0, polygons=chosen, mass=50.0,
                        friction=0.4)
    start = LoopState(*(tuple(PlaneState(*rng.normal(size=3) * 1e-3) for _ in range(2)) for _ in range(2)))
    unbounded = dataclasses.replace(CONFIG, max_pendulum=1e9, max_flywheel=1e9)
    python, compiled = both(inputs, config=unbounded, variant=variant, start=start, snapshot=snapshot)
    assert_same(python, compiled, limiter=variant == "ff3")


@pytest.mark.parametrize("variant", ["ff1", "ff2", "ff3"])
def test_a_divergence_is_where_the_compiled_loop_stopped(monkeypatch, variant):
    """Beyond a bound, the compiled loop says where (sample, plane, model) and the same error is raised as the
    reference raises, with its partial result, the reference not run."""
    from tests.compensation.loop.test_feedforward import diverging_inputs
    errors = raised_by_both(monkeypatch, DivergenceError, lambda: run_loop(diverging_inputs(), MODELS, CONFIG,
                                                                            variant, stage="fb"))
    assert str(errors[1]) == str(errors[0]) and errors[1].t == errors[0].t
    assert (errors[1].stage, errors[1].quantity) == (errors[0].stage, errors[0].quantity) == ("fb", errors[0].quantity)
    assert_same(errors[0].partial, errors[1].partial, limiter=variant == "ff3")  # friction binds (0.01)


@pytest.mark.parametrize("variant", ["ff2", "ff3"])
def test_a_rejected_limit_is_where_the_compiled_loop_stopped(monkeypatch, variant):
    """A non-finite force reaches the limiter: its ValueError from either, noting the stage and sample, the
    reference not run."""
    inputs = loop_cases()["binding"]
    force = inputs.force.copy()
    force[100, 0] = np.nan
    errors = raised_by_both(monkeypatch, ValueError, lambda: run_loop(dataclasses.replace(inputs, force=force), MODELS,
                                                                       CONFIG, variant, stage="fb"))
    messages = [(str(error), error.__notes__) for error in errors]
    assert messages[0] == messages[1]
    assert messages[0][0].startswith("forces and moments must be finite, got (nan, " if variant == "ff3"
                                     else "force range [nan, nan] is empty")
    assert messages[0][1] == [f"stage fb ({variant}), sample 100 (t = {inputs.t[100]:.6g} s)"]


def test_polygon_table():
    """Samples sharing a polygon object share its entry; flight is −1; vertices and areas as PreparedPolygon's; tails;
    as a sequence the polygons as given."""
    a, b = square(0.03), np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.05]])
    table = polygon_table([a, a, None, b, a])
    assert list(table) == [a, a, None, b, a] and table[3] is b and len(table) == 5
    assert table.prepared(1).vertices == PreparedPolygon(b).vertices
    assert table.index.tolist() == [0, 0, -1, 1, 0]
    assert table.offsets.tolist() == [0, 4, 7]
    np.testing.assert_array_equal(table.vertices, np.concatenate([a, b]))
    for i, polygon in enumerate((a, b)):
        prepared = PreparedPolygon(polygon)
        assert table.areas[i] == prepared.area2
    assert table[3:].index.tolist() == [1, 0]
    assert list(table[3:]) == [b, a]
    assert polygon_table(table) is table
    empty = polygon_table([None, None])
    assert empty.index.tolist() == [-1, -1] and empty.vertices.shape == (0, 2) and empty.areas.shape == (0,)


def test_pure_python_by_environment(monkeypatch):
    monkeypatch.setenv("GAITFIX_PURE_PYTHON", "1")
    try:
        assert not importlib.reload(compiled_loop).ENABLED
    finally:
        monkeypatch.delenv("GAITFIX_PURE_PYTHON")
        assert importlib.reload(compiled_loop).ENABLED


@pytest.mark.slow
def test_a_compensation_is_the_same(monkeypatch, biped130):
    """The 6 km/h run (flight phases, the limits binding) compensated with the compiled loop and the reference: the
    same output
    (to tolerances.PATTERN_ATOL, as the loops agree to rounding; its mdfd_* to a ZMP LIMITER_ZMP_ATOL apart more)."""
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.io import read_pattern

    sample_run = read_pattern(Path(__file__).parents[3] / "samples" / "patterns" / "biped130_run_6kmh.csv")
    outputs = []
    for enabled in (False, True):
        monkeypatch.setattr(compiled_loop, "ENABLED", enabled)
        outputs.append(compensate(sample_run, biped130).pattern)
    assert_patterns_close(outputs[1], outputs[0], limited_fz=float(np.max(outputs[0].stack("fz"))),
                          limited_h=float(np.min(sample_run.stack("body_z"))))  # the pendulums' height, about


def raised_by_both(monkeypatch, kind, call) -> list:
    """The exceptions of type ``kind`` that ``call()`` raises from the Python reference, then from the compiled
    loop with the reference patched out (so that nothing reruns in Python to raise)."""
    from gaitfix.compensation.loop import feedforward

    errors = []
    for enabled in (False, True):
        monkeypatch.setattr(compiled_loop, "ENABLED", enabled)
        if enabled:
            monkeypatch.setattr(feedforward, "run_reference", None)
        with pytest.raises(kind) as caught:
            call()
        errors.append(caught.value)
    return errors
