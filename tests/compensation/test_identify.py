"""Compensation models identified from the URDF, checked against the detailed model's dynamics."""

import math

import numpy as np
import pytest
from click.testing import CliRunner
from robots import BIPED130, copy_biped130, standing_pattern_of

from gaitfix.cli import cli
from gaitfix.compensation.identify import PARAMETERS, identify
from gaitfix.dynamics.centroidal import GRAVITY, evaluate, pad_at_rest
from gaitfix.kinematics.standard_posture import standard_posture
from gaitfix.model import load_robot

# plane: (body position column, body angle column, sign of θ in that column, horizontal axis)
PLANES = {"sagittal": ("body_x", "body_pitch", 1.0, 0), "lateral": ("body_y", "body_roll", -1.0, 1)}


@pytest.fixture(scope="module")
def models(biped130):
    return identify(biped130)


@pytest.fixture(scope="module")
def long_standing(biped130):
    """1 s at 200 Hz, and its detailed-model dynamics."""
    pattern = standing_pattern_of(biped130, duration=1.0)
    return pattern, evaluate(biped130, pattern)


def plane_moment(dynamics, plane: str) -> np.ndarray:
    """M of the plane about the desired ZMP: M_y (sagittal) or −M_x (lateral) [N·m]."""
    return dynamics.moment[:, 1] if plane == "sagittal" else -dynamics.moment[:, 0]


def bump(pattern):
    """s(t) = sin²(π t / T), 0 → 1 → 0 with zero rate at both ends, and s̈ by evaluate()'s own stencils.

    s̈ at sample k is taken exactly as gaitfix.dynamics.centroidal differentiates the padded pattern:
    ``c̈`` by the 3-point stencil (for the pendulum's force term), ``L̇`` as the central difference of
    central-difference rates (the 5-point-wide stencil, for the flywheel). Inside the pattern they
    agree with 2π²/T² cos(2π t/T); only at the two ends, where the padding at rest makes s̈ jump,
    do they differ (by up to half).
    """
    t, dt = pattern.t - pattern.t[0], pattern.dt
    s = np.sin(math.pi * t / pattern.duration) ** 2
    p1, p2 = pad_at_rest(s, 1), pad_at_rest(s, 2)
    narrow = (p1[2:] - 2 * p1[1:-1] + p1[:-2]) / dt**2
    wide = (p2[4:] - 2 * p2[2:-2] + p2[:-4]) / (4 * dt**2)
    return s, narrow, wide


def relative_error(measured: np.ndarray, predicted: np.ndarray) -> float:
    return float(np.max(np.abs(measured - predicted)) / np.max(np.abs(measured)))


def test_biped130_parameters_are_physical(biped130, models):
    for name in PLANES:
        plane = models.plane(name)
        assert all(math.isfinite(getattr(plane, key)) for key in PARAMETERS)
        # h: the moment per force of a body shift, the CoM height plus the legs' angular momentum.
        assert standard_posture(biped130).com[2] < plane.h < standard_posture(biped130).com[2] + 0.15
        assert 0 < plane.m_p <= biped130.mass
        assert plane.I > 0
        # Inclining forward (+pitch; lateral: −roll, towards +y) moves the upper body's CoM
        # forward, so the body must shift back: C < 0.
        assert plane.C < 0
        assert all(models.provenance[f"{name}.{key}"].startswith("identified") for key in PARAMETERS)
    with pytest.raises(ValueError):
        models.plane("frontal")


@pytest.mark.parametrize("plane", PLANES)
def test_pendulum_matches_the_detailed_model(biped130, models, long_standing, plane):
    """A 5 mm sin² body shift: ΔM = m_p (h ẍ_b − g x_b), ΔF = m_p ẍ_b (Takenaka 2009, Eq. 1–2).

    Shifting the body with the feet fixed also turns the legs, whose angular momentum adds ΔL̇
    (about 5 % of ΔM on biped130): ``h`` includes it, so the model matches to 1 %, where the
    CoM height alone would leave 5 %.
    """
    pattern, base = long_standing
    column, _, _, axis = PLANES[plane]
    model, amplitude = models.plane(plane), 0.005
    s, narrow, _ = bump(pattern)
    shifted = evaluate(biped130, pattern.with_columns(**{column: pattern.columns[column] + amplitude * s}))
    delta = plane_moment(shifted, plane) - plane_moment(base, plane)
    predicted = model.m_p * (model.h * amplitude * narrow - GRAVITY * amplitude * s)
    w = np.array([0.0, 1.0, 0.0]) if plane == "sagittal" else np.array([-1.0, 0.0, 0.0])
    leg_rate = (shifted.angular_momentum_rate - base.angular_momentum_rate) @ w
    force = shifted.force[:, axis] - base.force[:, axis]

    assert relative_error(delta, predicted) < 0.01
    com_height_only = model.m_p * (standard_posture(biped130).com[2] * amplitude * narrow - GRAVITY * amplitude * s)
    assert relative_error(delta, com_height_only + leg_rate) < 0.005
    assert relative_error(force, model.m_p * amplitude * narrow) < 0.01


@pytest.mark.parametrize("plane", PLANES)
def test_flywheel_matches_the_detailed_model(biped130, models, long_standing, plane):
    """A 0.01 rad sin² inclination with the body shifted by C θ: CoM still, ΔM = I θ̈ (Eq. 4–5)."""
    pattern, base = long_standing
    column, angle, sign, axis = PLANES[plane]
    model, amplitude = models.plane(plane), 0.01
    s, _, wide = bump(pattern)
    theta = amplitude * s
    moved = evaluate(biped130, pattern.with_columns(**{column: pattern.columns[column] + model.C * theta,
                                                       angle: sign * theta}))
    delta = plane_moment(moved, plane) - plane_moment(base, plane)
    com_motion = np.max(np.abs(moved.com[:, axis] - base.com[:, axis]))
    shift_alone = model.m_p / biped130.mass * abs(model.C) * amplitude

    assert com_motion < 0.02 * shift_alone
    assert relative_error(delta, model.I * amplitude * wide) < 0.03


def test_massless_legs_move_with_the_body(massless_legs_robot):
    models = identify(massless_legs_robot)
    for name in PLANES:
        assert models.plane(name).m_p == pytest.approx(massless_legs_robot.mass, rel=1e-3)


def test_config_overrides_replace_identified_values(tmp_path, models):
    text = BIPED130.read_text() + "\n[compensation.sagittal]\nm_p = 30.0\n\n[compensation.lateral]\nC = -0.1\n"
    overridden = identify(load_robot(copy_biped130(tmp_path, config_text=text)))
    assert overridden.sagittal.m_p == 30.0
    assert "robot config" in overridden.provenance["sagittal.m_p"]
    assert overridden.lateral.C == -0.1
    assert overridden.provenance["lateral.C"] == "robot config [compensation.lateral] C"
    assert overridden.lateral.m_p == pytest.approx(models.lateral.m_p)
    assert overridden.sagittal.I == pytest.approx(models.sagittal.I)
    assert overridden.provenance["sagittal.I"].startswith("identified")


def test_cli_prints_all_eight_parameters():
    result = CliRunner().invoke(cli, ["identify", "--robot", str(BIPED130)], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].split()[:3] == ["plane", "parameter", "value"]
    rows = {tuple(line.split()[:2]) for line in lines[1:]}
    assert rows == {(plane, key) for plane in PLANES for key in PARAMETERS}
