"""PlotSamples: a short pattern's plots draw every sample (the whole report's plots, byte for byte); a long
one's keep each bucket's extremes of every plotted series, a number of samples bounded by the buckets."""

import numpy as np
import pytest
from click.testing import CliRunner
from robots import BIPED130

from gaitfix.cli import cli
from gaitfix.dynamics.centroidal import PER_SAMPLE
from gaitfix.reporting.decimate import PLOT_BUCKETS, PlotSamples, plotted_series
from gaitfix.reporting.metrics import BlockSamples, report
from gaitfix.reporting.plots import report_plots
from gaitfix.reporting.stream import stream_report
from tests.reporting.test_stream import there_and_back

FIELDS = ("considered", "real_zmp", "desired_margin", "real_margin", "effort_ratio")


@pytest.mark.slow
def test_a_short_pattern_plots_every_sample_as_the_whole_report_does(biped130, walk_pattern):
    assert len(walk_pattern) <= PLOT_BUCKETS
    whole = report(walk_pattern, biped130)
    streamed = stream_report(walk_pattern, biped130, window=500, plots=True)
    assert streamed.plot_pattern.columns.keys() == walk_pattern.columns.keys()
    for name, values in walk_pattern.columns.items():
        assert np.array_equal(streamed.plot_pattern.columns[name], values), name
    for name in FIELDS:
        assert np.array_equal(getattr(streamed.plot_report, name), getattr(whole, name), equal_nan=True), name
    for name in PER_SAMPLE:
        assert np.array_equal(getattr(streamed.plot_report.dynamics, name), getattr(whole.dynamics, name),
                              equal_nan=True), name
    assert streamed.plot_report.summary == whole.summary
    for mine, theirs in zip(report_plots(streamed.plot_pattern, streamed.plot_report, biped130),
                            report_plots(walk_pattern, whole, biped130)):
        assert mine.png == theirs.png, mine.name


@pytest.fixture(scope="module")
def long_case(biped130, walk_pattern):
    pattern = there_and_back(walk_pattern, 3)
    return pattern, report(pattern, biped130)


@pytest.mark.parametrize("window", [10**9, 1000, 333])  # one block, and windows cutting buckets
def test_each_bucket_keeps_its_extremes_of_every_series(biped130, long_case, window):
    """Windows that cut buckets anywhere: every bucket's smallest and largest value of every plotted series
    is among the kept samples, at most 2 + 2 S samples a bucket piece are kept, in time order."""
    pattern, whole = long_case
    buckets = 40
    kept = PlotSamples(pattern, biped130.config.friction, buckets)
    samples = BlockSamples(*(getattr(whole, name) for name in FIELDS))
    for a in range(0, len(pattern), window):
        b = min(a + window, len(pattern))
        kept.add(a, pattern.rows(a, b), whole.dynamics.rows(a, b),
                 BlockSamples(*(getattr(samples, name)[a:b] for name in FIELDS)))
    plot_pattern, plot_report = kept.result(whole.summary)
    index = np.concatenate(kept._index)
    assert np.all(np.diff(index) > 0) and np.array_equal(plot_pattern.t, pattern.t[index])
    series = plotted_series(pattern, whole.dynamics, samples, biped130.config.friction)
    kept_series = plotted_series(plot_pattern, plot_report.dynamics, BlockSamples(
        *(getattr(plot_report, name) for name in FIELDS)), biped130.config.friction)
    assert np.array_equal(kept_series, series[index], equal_nan=True)
    bucket = np.arange(len(pattern)) // kept.size
    pieces = np.unique(np.stack([bucket, np.arange(len(pattern)) // window]), axis=1).shape[1]
    assert len(index) <= pieces * (2 + 2 * series.shape[1])
    assert len(index) < len(pattern) / 2
    for k in range(bucket[-1] + 1):
        own, mine = series[bucket == k], kept_series[bucket[index] == k]
        assert np.array_equal(np.nanmax(own, axis=0), np.nanmax(mine, axis=0), equal_nan=True), k
        assert np.array_equal(np.nanmin(own, axis=0), np.nanmin(mine, axis=0), equal_nan=True), k


@pytest.mark.slow
def test_report_plots_and_html_of_a_long_pattern(long_case, tmp_path):
    """More samples than buckets: the command draws the kept samples and writes the plots and the page."""
    pattern, whole = long_case
    assert len(pattern) > PLOT_BUCKETS
    from gaitfix.io import write_pattern

    source = tmp_path / "laps.csv"
    write_pattern(pattern, source)
    result = CliRunner().invoke(cli, ["report", str(source), "--robot", str(BIPED130), "--plots",
                                      str(tmp_path / "plots"), "--html", str(tmp_path / "r.html"),
                                      "--json", str(tmp_path / "r.json")], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["joint_effort.png", "moment_force.png",
                                                                       "zmp_error.png", "zmp_top.png"]
    assert (tmp_path / "r.html").stat().st_size > 50_000
    import json

    written = json.loads((tmp_path / "r.json").read_text())
    assert written == {**whole.summary, "pattern": "laps.csv"}
