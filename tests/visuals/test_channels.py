"""gaitfix.visuals.channels: every message valid by its published schema, the scene what ``gaitfix report``
measures, and the pattern channel as it was (read, reported, diffed, converted losslessly)."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from foxglove_messages import decoded_messages
from robots import BIPED130

from gaitfix.cli import cli as main
from gaitfix.dynamics.support import support_polygons
from gaitfix.io import read_metadata, read_pattern, write_pattern
from gaitfix.reporting.metrics import ReportAccumulator, report
from gaitfix.visuals.channels import (
    DESCRIPTION_TOPIC,
    METRICS_TOPIC,
    ROBOT_TF_TOPIC,
    SCENE_TOPIC,
    STATE_COLUMNS,
    write_visual_pattern,
)
from gaitfix.visuals.joint_effort import EFFORT_TOPIC
from gaitfix.visuals.links import link_tree
from gaitfix.visuals.scene import FRICTION_RADIUS, POINTS, POLYGON


@pytest.fixture(scope="module")
def compensated(biped130, walk_pattern):
    from gaitfix.compensation.pipeline import compensate

    return compensate(walk_pattern, biped130)


@pytest.fixture(scope="module")
def files(biped130, compensated, tmp_path_factory):
    """The compensated walk with and without the visual channels."""
    folder = tmp_path_factory.mktemp("channels")
    visual, plain = folder / "visual.mcap", folder / "plain.mcap"
    write_visual_pattern(compensated.pattern, visual, biped130, {"robot": biped130.name},
                         dynamics=compensated.output.dynamics)
    write_pattern(compensated.pattern, plain, {"robot": biped130.name})
    return visual, plain


@pytest.fixture(scope="module")
def messages(files):
    return decoded_messages(files[0])  # every message validated against its schema


def test_every_channel_is_there_and_valid(messages, compensated):
    n = len(compensated.pattern)
    assert {topic: len(m) for topic, m in messages.items() if topic != SCENE_TOPIC} == {
        "/gait/pattern": n, ROBOT_TF_TOPIC: n, METRICS_TOPIC: n, EFFORT_TOPIC: n, DESCRIPTION_TOPIC: 1}
    assert 0 < len(messages[SCENE_TOPIC]) < n
    times = [ns for ns, _ in messages[ROBOT_TF_TOPIC]]
    assert times == [round(t * 1e9) for t in compensated.pattern.t.tolist()]
    assert [ns for ns, _ in messages[METRICS_TOPIC]] == times
    assert [ns for ns, _ in messages[EFFORT_TOPIC]] == times


def test_urdf_travels_with_the_file(files, biped130, messages):
    from mcap.reader import make_reader

    urdf = biped130.config.urdf.read_text()
    with open(files[0], "rb") as stream:
        attachments = list(make_reader(stream).iter_attachments())
    assert [(a.name, a.media_type, a.data.decode()) for a in attachments] == [
        (biped130.config.urdf.name, "application/xml", urdf)]
    assert messages[DESCRIPTION_TOPIC][0][1] == {"data": urdf}


def _points(messages, robot, rotations: bool = False) -> dict[str, np.ndarray]:
    """World position (N, 3) (or orientation (N, 4)) of each frame after the links (children of world)."""
    links = len(link_tree(robot).names)
    out: dict[str, list] = {}
    for _, message in messages[ROBOT_TF_TOPIC]:
        for transform in message.transforms[links:]:
            assert transform.parent_frame_id == "world"
            t, r = transform.translation, transform.rotation
            out.setdefault(transform.child_frame_id, []).append([r.x, r.y, r.z, r.w] if rotations else [t.x, t.y, t.z])
    return {name: np.array(values) for name, values in out.items()}


def test_pattern_frames_as_the_pattern_writer_writes_them(messages, biped130, compensated):
    from gaitfix.io.mcapfile import TF_FRAMES, rpy_to_quaternion

    pattern = compensated.pattern
    positions, rotations = _points(messages, biped130), _points(messages, biped130, rotations=True)
    for frame in TF_FRAMES:
        np.testing.assert_array_equal(positions[frame], np.column_stack([pattern.columns[f"{frame}_{a}"] for a in "xyz"]))
        rpy = np.column_stack([pattern.columns[f"{frame}_{a}"] for a in ("roll", "pitch", "yaw")])
        np.testing.assert_array_equal(rotations[frame], rpy_to_quaternion(rpy))


def test_points_are_what_report_computes(messages, biped130, compensated):
    pattern, dynamics = compensated.pattern, compensated.output.dynamics
    samples = ReportAccumulator(biped130).add(pattern, dynamics)
    points = _points(messages, biped130)
    assert set(points) == {*POINTS, "body", "lfoot", "rfoot"} - {"cop_measured"}  # no replay here
    np.testing.assert_array_equal(points["zmp_detailed"][:, :2], samples.real_zmp)
    np.testing.assert_array_equal(points["zmp_desired"], pattern.zmp)
    np.testing.assert_array_equal(points["zmp_input"][:, :2], np.column_stack([pattern.columns["zmp0_x"],
                                                                                 pattern.columns["zmp0_y"]]))
    np.testing.assert_array_equal(points["com"], dynamics.com)
    np.testing.assert_array_equal(points["com_ground"][:, :2], dynamics.com[:, :2])
    force, mu = dynamics.force, biped130.config.friction
    use = np.linalg.norm(force[:, :2], axis=1) / (mu * force[:, 2])
    np.testing.assert_allclose(np.linalg.norm(points["friction"] - points["zmp_detailed"], axis=1),
                               FRICTION_RADIUS * use, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(points["friction"][:, :2] - points["zmp_detailed"][:, :2],
                               FRICTION_RADIUS * force[:, :2] / (mu * force[:, 2:]), rtol=1e-12, atol=1e-15)


def test_polygon_is_the_reports(messages, biped130, compensated):
    """At every sample the polygon last sent is the support polygon the report measures margins against."""
    pattern = compensated.pattern
    expected = support_polygons(biped130, pattern)
    updates = iter(messages[SCENE_TOPIC])
    pending = next(updates, None)
    current = None
    for k, ns in enumerate(round(t * 1e9) for t in pattern.t.tolist()):
        while pending is not None and pending[0] <= ns:
            update = pending[1]
            for entity in update.entities:
                if entity.id == POLYGON:
                    assert entity.frame_id == "world" and not entity.frame_locked
                    current = np.array([[p.x, p.y] for p in entity.lines[0].points])
            if any(d.id == POLYGON for d in update.deletions):
                current = None
            pending = next(updates, None)
        if expected[k] is None:
            assert current is None
        else:
            np.testing.assert_array_equal(current, expected[k])


def test_metrics_are_the_reports(messages, biped130, compensated):
    pattern, dynamics = compensated.pattern, compensated.output.dynamics
    summary = report(pattern, biped130, dynamics=dynamics).summary
    metrics = [m for _, m in messages[METRICS_TOPIC]]
    considered = ~pattern.in_flight & (dynamics.force[:, 2] > 0.1 * dynamics.weight)
    ratio = np.array([m["friction_ratio"] for m in metrics], dtype=float)
    error = np.array([m["zmp_error_mm"] for m in metrics], dtype=float)
    assert round(float(ratio[considered].max()), 6) == summary["friction"]["worst_ratio"]
    assert round(float(error[considered].max()), 2) == pytest.approx(summary["zmp_error"]["max_mm"], abs=0.006)
    np.testing.assert_allclose([m["friction_use"] for m in metrics], ratio / biped130.config.friction)
    for name in STATE_COLUMNS:
        assert [m[name] for m in metrics] == pattern.columns[name].tolist()


def test_pattern_channel_reads_as_before(files):
    visual, plain = (read_pattern(path) for path in files)
    assert list(visual.columns) == list(plain.columns)
    for name in plain.columns:
        assert visual.columns[name].tobytes() == plain.columns[name].tobytes()
    assert read_metadata(files[0]) == read_metadata(files[1])


def test_report_and_diff_read_a_visual_file(files, tmp_path):
    runner = CliRunner()
    outputs = []
    for path in files:
        result = runner.invoke(main, ["report", str(path), "--robot", str(BIPED130), "--json", str(tmp_path / "r.json")])
        assert result.exit_code == 0, result.output
        outputs.append((tmp_path / "r.json").read_text().replace(path.name, "NAME"))
    assert outputs[0] == outputs[1]
    result = runner.invoke(main, ["diff", str(files[0]), str(files[1]), "--atol", "0"])
    assert result.exit_code == 0, result.output


def test_mcap_csv_mcap_lossless(files, tmp_path):
    runner = CliRunner()
    csv, back = tmp_path / "walk.csv", tmp_path / "back.mcap"
    assert runner.invoke(main, ["convert", str(files[0]), str(csv)]).exit_code == 0
    result = runner.invoke(main, ["convert", str(csv), str(back), "--robot", str(BIPED130)])
    assert result.exit_code == 0, result.output
    original, again = read_pattern(files[0]), read_pattern(back)
    for name in original.columns:
        assert again.columns[name].tobytes() == original.columns[name].tobytes()
    assert METRICS_TOPIC in decoded_messages(back)


def test_no_visuals_writes_the_plain_file(tmp_path):
    runner = CliRunner()
    plain, visual = tmp_path / "plain.mcap", tmp_path / "visual.mcap"
    common = ["generate", "walk", "--robot", str(BIPED130), "--speed", "2", "--steps", "2"]
    assert runner.invoke(main, [*common, "-o", str(plain), "--no-visuals"]).exit_code == 0
    assert runner.invoke(main, [*common, "-o", str(visual)]).exit_code == 0
    pattern = read_pattern(plain)
    write_pattern(pattern, tmp_path / "again.mcap", read_metadata(plain))
    assert plain.read_bytes() == (tmp_path / "again.mcap").read_bytes()
    assert visual.stat().st_size > plain.stat().st_size
    assert set(decoded_messages(plain)) == {"/gait/pattern", "/tf"}


def test_compensate_writes_the_stage_table(tmp_path):
    from robots import WALK_4KMH

    runner = CliRunner()
    out, plain = tmp_path / "out.mcap", tmp_path / "plain.mcap"
    result = runner.invoke(main, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o", str(out)])
    assert result.exit_code == 0, result.output
    stages = decoded_messages(out)["/gait/stages"]
    assert len(stages) == 1
    table = stages[0][1]
    assert [row["stage"] for row in table["stages"]] == ["input", "knee", "ff", "fb"]
    printed = result.output.splitlines()
    for row in table["stages"]:
        assert any(line.split() == " ".join(row.values()).split() for line in printed)
    assert all(note in result.output for note in table["notes"])
    result = runner.invoke(main, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o", str(plain),
                                  "--no-visuals"])
    assert result.exit_code == 0, result.output
    assert set(decoded_messages(plain)) == {"/gait/pattern", "/tf"}
    for name, column in read_pattern(plain).columns.items():
        assert read_pattern(out).columns[name].tobytes() == column.tobytes()


def test_layout_names_topics_and_fields_the_files_have(tmp_path):
    """docs/foxglove/gaitfix-layout.json: every panel it lays out exists, every topic path it reads is in a
    compensated walk's MCAP, with that field in its messages."""
    import json

    from robots import ROOT, WALK_4KMH

    layout = json.loads((ROOT / "docs" / "foxglove" / "gaitfix-layout.json").read_text())
    ids = set()

    def panels(node):
        if isinstance(node, str):
            ids.add(node)
        else:
            panels(node["first"]), panels(node["second"])

    panels(layout["layout"])
    assert ids == set(layout["configById"])
    out = tmp_path / "out.mcap"
    assert CliRunner().invoke(main, ["compensate", str(WALK_4KMH), "--robot", str(BIPED130), "-o", str(out)]).exit_code == 0
    messages = decoded_messages(out)
    paths = [p["value"] for config in layout["configById"].values() for p in config.get("paths", [])]
    paths += [config["topicPath"] for config in layout["configById"].values() if "topicPath" in config]
    assert paths
    for path in paths:
        topic, _, field = path.partition(".")
        assert topic in messages, path
        assert field in messages[topic][0][1], path
    three = layout["configById"]["3D!gaitfix"]
    assert three["layers"]["urdf"]["topic"] in messages
    assert set(three["topics"]) <= set(messages)
    assert three["followTf"] in {t.child_frame_id for t in messages["/tf"][0][1].transforms}


def test_measured_cop_is_a_point(biped130, walk_pattern, tmp_path):
    pattern = walk_pattern.rows(0, 200)
    cop = pattern.zmp[:, :2] + 0.01
    cop[50:60] = np.nan  # no vertical force: the point goes 1 m under the ground
    path = tmp_path / "replayed.mcap"
    write_visual_pattern(pattern, path, biped130, cop=cop)
    messages = decoded_messages(path)
    points = _points(messages, biped130)["cop_measured"]
    inside = ~np.isnan(cop).any(axis=1)
    np.testing.assert_array_equal(points[inside, :2], cop[inside])
    np.testing.assert_array_equal(points[~inside, 2], pattern.zmp[~inside, 2] - 1.0)
    assert any(e.id == "cop_measured" for _, update in messages[SCENE_TOPIC] for e in update.entities)


@pytest.mark.slow
def test_replay_writes_the_mcap(biped130, standing_pattern, tmp_path):
    from gaitfix.io import write_pattern as write

    source, out = tmp_path / "stand.csv", tmp_path / "stand.mcap"
    write(standing_pattern, source)
    result = CliRunner().invoke(main, ["replay", str(source), "--robot", str(BIPED130), "--mcap", str(out)])
    assert result.exit_code == 0, result.output
    messages = decoded_messages(out)
    assert "cop_measured" in _points(messages, biped130)
    assert "replay" in read_metadata(out)
