"""Issue 17, item 2: on soles coplanar and level the contact wrench cone's limits are today's polygon and
friction disc, on every existing test pattern (the samples, the golden case's input and output, the PlaCo walks).

Per pattern: every sample's soles are level and coplanar (:func:`~gaitfix.dynamics.contact_wrench.level_coplanar`),
so the report's ``friction`` and ``support`` sections are the polygon's and the disc's, computed here from the
report's own margins and forces as the report computed them before the cone; and on considered samples away from
the polygon's edge (1 mm) the cone's moment limit (unbounded friction) says inside exactly where the polygon does.
"""

from __future__ import annotations

import numpy as np
import placo_acceptance as acceptance
import pytest
from robots import BIPED130, PATTERNS, ROOT

import gaitfix
from gaitfix.dynamics.contact_wrench import UNBOUNDED_FRICTION, level_coplanar, soles_in_contact, wrench_feasible
from gaitfix.reporting.sections import Friction, Support

pytestmark = pytest.mark.slow  # 15 patterns reported

FILES = sorted(p for p in PATTERNS.glob("*.csv") if "_stairs_" not in p.stem) \
    + [ROOT / "tests/golden/biped130_walk_4kmh_default/expected.csv"] + acceptance.pattern_files()
"""The samples on level ground (the stair samples' soles are not coplanar), the golden case, PlaCo's walks."""


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    found = {"biped130": gaitfix.load_robot(BIPED130)}
    try:
        configs = acceptance.write_configs(tmp_path_factory.mktemp("configs"))
    except LookupError:
        return found
    return found | {name: gaitfix.load_robot(path) for name, path in configs.items() if name != "biped130"}


@pytest.mark.parametrize("path", FILES, ids=[f"{p.parent.name}/{p.stem}" for p in FILES])
def test_the_cone_on_level_coplanar_soles_is_the_polygon_and_the_disc(path, robots):
    name = path.stem.split("_")[0] if path.parent.name == "placo" else "biped130"
    if name not in robots:
        pytest.skip("example-robot-data is not installed: no Talos/G1")
    robot = robots[name]
    pattern = gaitfix.read_pattern(path, robot)
    assert level_coplanar(pattern).all()
    result = gaitfix.report(pattern, robot)
    considered, t, force = result.considered, pattern.t, result.dynamics.force
    friction, support = Friction(robot.config.friction), Support()
    friction.add(t[considered], force[considered])
    support.add(t[considered], result.desired_margin[considered], result.real_margin[considered])
    assert result.summary["friction"] == friction.summary()
    assert result.summary["support"] == support.summary()
    rows = np.flatnonzero(considered & (np.abs(result.real_margin) > 1e-3))
    zmp = pattern.zmp
    for k in rows[:: max(1, len(rows) // 40)].tolist():
        inside = wrench_feasible(soles_in_contact(robot, pattern, k), zmp[k], force[k], result.dynamics.moment[k],
                                 UNBOUNDED_FRICTION)
        assert inside == (result.real_margin[k] > 0), (k, result.real_margin[k])
