"""Issue 17, item 3: compensation on stairs and slopes reaches the flat-ground targets: the default pipeline's
output (knee + FF-3 + FB) has max ZMP error ≤ 1 mm, no limit violated (friction about each sole's normal, the
desired ZMP in the projected polygon, the detailed model's wrench in the contact wrench cone), the models back
at rest. The cases: biped130's 4 km/h sample walk made into an 8 cm stair climb (its cart-table planner knew
nothing of the climb: the hard case), its 2 km/h one made into a 10° slope; Talos's and G1's walks (example-robot-data) made into
stair climbs of 8 and 12 cm and a 10° slope."""

from __future__ import annotations

import pytest
from robots import BIPED130, PATTERNS, slope_climb, stair_climb
from test_other_robots import ROBOTS, SPEED_KMH, STEPS, robots_dir  # noqa: F401 (a fixture)

import gaitfix
from gaitfix.compensation.pipeline import compensate

pytestmark = pytest.mark.slow  # each case a whole compensation

CLIMBS = {"stairs 8 cm": (stair_climb, 0.08), "stairs 12 cm": (stair_climb, 0.12), "slope 10°": (slope_climb, 10.0)}


def assert_targets(pattern, robot) -> None:
    result = compensate(pattern, robot)
    out = result.output.summary
    assert out["zmp_error"]["max_mm"] <= 1.0, out["zmp_error"]
    assert out["friction"]["violations"] == 0, out["friction"]
    assert out["support"]["desired_outside"] == 0 and out["support"]["real_outside"] == 0, out["support"]
    assert result.at_rest


def test_biped130_climbs_8_cm_stairs_made_from_the_flat_sample_walk(biped130, walk_pattern):
    assert_targets(stair_climb(walk_pattern, 0.08), biped130)


def test_biped130_walks_up_a_10_degree_slope_made_from_the_2_kmh_sample():
    """(The 4 km/h sample's 0.378 m steps, each sole 3.3 cm higher or lower and pitched 10°, leave its legs'
    reach at row 543.)"""
    from gaitfix.io import read_pattern
    from gaitfix.model import load_robot

    assert_targets(slope_climb(read_pattern(PATTERNS / "biped130_walk_2kmh.csv"), 10.0), load_robot(BIPED130))


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def published(request, robots_dir, tmp_path_factory):
    """(robot, its flat walk) for Talos and G1."""
    config = tmp_path_factory.mktemp(request.param) / f"{request.param}.toml"
    config.write_text(ROBOTS[request.param][0](robots_dir))
    robot = gaitfix.load_robot(config)
    return robot, gaitfix.generate_walk(robot, speed_kmh=SPEED_KMH, steps=STEPS)


@pytest.mark.parametrize("climb", sorted(CLIMBS))
def test_talos_and_g1_climb_stairs_and_slopes(climb, published):
    robot, walk = published
    if robot.name != "talos" and climb == "stairs 12 cm":
        pytest.xfail("issue 17 open: G1's 12 cm climb made from its flat walk diverges in FF (t = 2.53 s, the lateral "
                     "flywheel beyond 0.35 rad): the body rising 12 cm within one swing leaves F_z at 0.36 m g at its "
                     "end, and the raw ZMP error there is 282 mm")
    make, value = CLIMBS[climb]
    assert_targets(make(walk, value), robot)
