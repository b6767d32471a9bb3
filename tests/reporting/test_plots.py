"""The PNG plots of `report --plots` and `compensate --plots`: files, sizes, shading, what is drawn."""

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.image import imread
from robots import BIPED130, PATTERNS, WALK_4KMH

from gaitfix.cli import cli
from gaitfix.reporting import report
from gaitfix.reporting.plots import DPI, compensation_plots, considered_error, report_plots, write_plots

RUN_6KMH = PATTERNS / "biped130_run_6kmh.csv"
REPORT_PLOTS = ("zmp_error", "moment_force", "zmp_top", "joint_effort")
FLIGHT_RGB = np.array([0xCF, 0xE3, 0xFF]) / 255.0  # the flight shading
DOUBLE_SUPPORT_RGB = np.full(3, 0.85)  # the double-support shading


def pixels_of(image: np.ndarray, rgb: np.ndarray) -> int:
    """How many pixels of an RGB(A) image have the colour ``rgb`` (0..1), to PNG precision."""
    return int(np.sum(np.all(np.abs(image[:, :, :3] - rgb) < 1.5 / 255, axis=2)))


@pytest.fixture(scope="module")
def report_plot_dirs(tmp_path_factory):
    """`gaitfix report --plots` of the shipped run and walk: {name: folder}."""
    folders = {}
    for source in (RUN_6KMH, WALK_4KMH):
        folder = tmp_path_factory.mktemp(source.stem)
        result = CliRunner().invoke(cli, ["report", str(source), "--robot", str(BIPED130), "--plots", str(folder)],
                                    catch_exceptions=False)
        assert result.exit_code == 0, result.output
        folders[source.stem] = folder
    return folders


@pytest.fixture(scope="module")
def short_compensation(biped130):
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.generate.walk import generate_walk

    return compensate(generate_walk(biped130, speed_kmh=3.0, steps=3), biped130)


@pytest.mark.slow
@pytest.mark.parametrize("sample", [RUN_6KMH.stem, WALK_4KMH.stem])
def test_report_writes_the_three_plots_as_pngs_with_their_figure_size(report_plot_dirs, sample):
    folder = report_plot_dirs[sample]
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"{name}.png" for name in REPORT_PLOTS)
    for name in REPORT_PLOTS:
        data = (folder / f"{name}.png").read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 20_000
    height, width = imread(folder / "zmp_error.png").shape[:2]
    assert (width, height) == (10 * DPI, 6 * DPI)


@pytest.mark.slow
def test_flight_is_shaded_on_the_run_only_and_double_support_on_both(report_plot_dirs):
    run = imread(report_plot_dirs[RUN_6KMH.stem] / "zmp_error.png")
    walk = imread(report_plot_dirs[WALK_4KMH.stem] / "zmp_error.png")
    assert pixels_of(run, FLIGHT_RGB) > 2_000
    assert pixels_of(walk, FLIGHT_RGB) == 0
    assert pixels_of(run, DOUBLE_SUPPORT_RGB) > 10_000 and pixels_of(walk, DOUBLE_SUPPORT_RGB) > 10_000


def test_plotted_error_is_the_reports_considered_error(biped130):
    """Touchdown and lift-off samples (tiny F_z, errors of metres) are gaps, as in the report's max."""
    from gaitfix.io import read_pattern

    pattern = read_pattern(RUN_6KMH)
    result = report(pattern, biped130)
    error = considered_error(result)
    assert np.array_equal(np.isnan(error[:, 0]), ~result.considered)
    summary = result.summary["zmp_error"]
    assert 1e3 * np.nanmax(np.abs(error[:, 0])) == pytest.approx(summary["max_x_mm"], abs=1e-3)
    assert 1e3 * np.nanmax(np.linalg.norm(error, axis=1)) == pytest.approx(summary["max_mm"], abs=1e-3)
    everywhere = np.nan_to_num(result.dynamics.zmp_error)
    assert np.max(np.abs(everywhere)) > 1.5 * np.nanmax(np.abs(error))  # what the gaps leave out


@pytest.mark.slow
def test_compensation_writes_the_four_plots(short_compensation, biped130, tmp_path):
    plots = compensation_plots(short_compensation, biped130)
    assert [p.name for p in plots] == ["zmp_error", "models", "moment_force", "zmp_top"]
    written = write_plots(plots, tmp_path / "new" / "folder")
    for plot, path in zip(plots, written):
        assert path.name == f"{plot.name}.png" and path.read_bytes() == plot.png
        image = imread(path)
        assert image.shape[0] > 200 and image.shape[1] > 600
        assert np.std(image[:, :, :3]) > 0.05  # not blank


@pytest.mark.slow
def test_report_plots_take_the_pattern_name_and_leave_out_the_model_states(biped130, walk_pattern):
    plots = report_plots(walk_pattern, report(walk_pattern, biped130), biped130)
    assert [p.name for p in plots] == list(REPORT_PLOTS)
    assert WALK_4KMH.name in plots[0].title


@pytest.mark.slow
def test_stairs_get_their_profile_plot(tmp_path, biped130):
    """Off the floor, `report --plots` adds stair_profile.png (soles in contact from the side, their heights
    over time) with the other three; the flat walk has none (above)."""
    from gaitfix.io import read_pattern
    from gaitfix.reporting.plots import off_the_floor

    stairs = PATTERNS / "biped130_stairs_up.csv"
    assert off_the_floor(biped130, read_pattern(stairs)) and not off_the_floor(biped130, read_pattern(WALK_4KMH))
    result = CliRunner().invoke(cli, ["report", str(stairs), "--robot", str(BIPED130), "--plots", str(tmp_path)],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{n}.png" for n in (*REPORT_PLOTS, "stair_profile"))
    image = imread(tmp_path / "stair_profile.png")
    assert image.shape[:2] == (7 * DPI, 10 * DPI)
    assert pixels_of(image, DOUBLE_SUPPORT_RGB) > 1000  # the time axis is shaded
