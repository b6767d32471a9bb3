"""The report: keys of the contract, what it counts, and the uncompensated walk's error."""

import json

import numpy as np
import pytest
from robots import copy_biped130

from gaitfix.io.schema import validate
from gaitfix.model import load_robot
from gaitfix.reporting import report
from gaitfix.reporting.table import format_report


@pytest.fixture(scope="module")
def walk_report(biped130, walk_pattern):
    return report(walk_pattern, biped130)


def test_walk_report_matches_the_schema_and_the_contract_keys(walk_report):
    summary = walk_report.summary
    validate(json.loads(json.dumps(summary)), "report")
    assert summary["robot"] == "biped130"
    assert summary["pattern"] == "biped130_walk_4kmh.csv"
    assert summary["zmp_shift"] == {"max_mm": 0.0, "rms_mm": 0.0}
    assert summary["flight"]["samples"] == 0


def test_uncompensated_walk_has_a_real_error_of_tens_of_mm(walk_report):
    """The knee-less cart-table model is really wrong for biped130 (README records the number)."""
    error = walk_report.summary["zmp_error"]
    assert 20.0 < error["max_mm"] < 200.0
    assert error["rms_mm"] > 5.0
    assert error["max_mm"] >= max(error["max_x_mm"], error["max_y_mm"])
    dyn = walk_report.dynamics
    norm = np.linalg.norm(dyn.zmp_error[walk_report.considered], axis=1)
    assert error["max_mm"] == pytest.approx(1e3 * norm.max(), abs=1e-3)
    assert error["rms_mm"] == pytest.approx(1e3 * np.sqrt(np.mean(norm**2)), abs=1e-3)


def test_desired_zmp_of_the_sample_walk_stays_in_the_support_polygon(walk_report):
    assert walk_report.summary["support"]["desired_outside"] == 0
    assert walk_report.summary["support"]["min_margin_mm"] > 0


def test_friction_violations_are_counted_against_the_configs_mu(tmp_path, walk_pattern, walk_report):
    worst = walk_report.summary["friction"]["worst_ratio"]
    text = (copy_biped130(tmp_path)).read_text().replace("friction = 0.7", f"friction = {0.5 * worst!r}")
    (tmp_path / "biped130.toml").write_text(text)
    slippery = report(walk_pattern, load_robot(tmp_path / "biped130.toml")).summary["friction"]
    assert slippery["violations"] > 0
    assert slippery["worst_ratio"] == pytest.approx(worst)
    assert slippery["times_s"] and slippery["t_worst_s"] is not None


def test_min_force_selects_the_considered_samples(biped130, walk_pattern, walk_report):
    strict = report(walk_pattern, biped130, min_force=0.9, dynamics=walk_report.dynamics)
    assert strict.summary["considered_samples"] < walk_report.summary["considered_samples"]
    fz = walk_report.dynamics.force[:, 2]
    assert strict.summary["considered_samples"] == int(np.sum(fz > 0.9 * walk_report.dynamics.weight))


def test_flight_samples_report_the_force_the_model_needs(biped130, standing_pattern):
    n = len(standing_pattern)
    off = np.ones(n)
    off[n // 2 :] = 0.0
    pattern = standing_pattern.with_columns(lfoot_contact=off, rfoot_contact=off)
    flight = report(pattern, biped130).summary["flight"]
    assert flight["samples"] == n - n // 2
    # Standing still "in flight" is inconsistent: the model needs its whole weight.
    assert flight["max_force_n"] == pytest.approx(biped130.mass * 9.81, rel=1e-9)
    assert flight["max_force_fraction"] == pytest.approx(1.0)


def test_joint_limit_violations_name_joint_and_time(biped130, standing_pattern):
    n = len(standing_pattern)
    elbow = np.full(n, -0.3)
    elbow[10:] = 1.0  # beyond the elbow's upper limit 0; and a velocity jump
    summary = report(standing_pattern.with_columns(q_l_elbow=elbow), biped130).summary["joint_limits"]
    assert summary["position_violations"] == n - 10
    kinds = {(w["joint"], w["kind"]) for w in summary["worst"]}
    assert ("l_elbow", "position") in kinds and ("l_elbow", "velocity") in kinds


def test_table_mentions_every_section(walk_report):
    text = format_report(walk_report.summary)
    for word in ("ZMP error max", "ZMP error RMS", "friction", "support", "ZMP shift", "flight", "joint limits"):
        assert word in text
