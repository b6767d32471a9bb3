"""``gaitfix report``: measure how well the URDF model follows a pattern."""

from __future__ import annotations

import click

from gaitfix.cli.common import given_options, robot_option, write_json
from gaitfix.cli.types import FiniteFloat
from gaitfix.errors import CheckFailed


@click.command()
@click.argument("pattern_path", metavar="PATTERN", type=click.Path(dir_okay=False))
@robot_option
@click.option("--json", "json_path", type=click.Path(dir_okay=False), help="Write the report as JSON here.")
@click.option("--fail-above", type=FiniteFloat(unit="mm"), metavar="MM", help="Exit 1 when the max ZMP error exceeds MM millimetres.")
@click.option(
    "--min-force",
    type=FiniteFloat(),
    default=0.1,
    show_default=True,
    metavar="FRACTION",
    help="Consider only samples whose detailed-model F_z exceeds this fraction of the weight.",
)
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False),
              help="Write PNG plots here: ZMP error over time, moment and force against friction, ZMP from above.")
@click.option("--html", "html_path", type=click.Path(dir_okay=False),
              help="Write one self-contained HTML report here (table, plots, input hashes, options).")
@click.option("--fail-on", "fail_on", type=click.Choice(["effort"]), multiple=True,
              help="Exit 1 when a joint torque exceeds its URDF effort limit (effort); repeatable.")
def report(pattern_path, robot_path, json_path, fail_above, min_force, plots_dir, html_path, fail_on):
    """Measure how well the robot's URDF model follows PATTERN.

    Prints the equivalent ZMP error (max, RMS), friction use, support
    polygon margins, ZMP shift, flight consistency and joint-limit
    violations (positions, velocities, and the joint torques of the
    detailed model's inverse dynamics against the URDF efforts); --json
    writes them per schemas/report.schema.json; --fail-on effort exits 1
    when a torque exceeds its effort limit.
    --plots writes zmp_error.png, moment_force.png, zmp_top.png and
    joint_effort.png;
    --html one page with the same table and plots embedded, the input's
    and the robot files' SHA-256, the gaitfix version and these options,
    that opens offline (no scripts, no external references).

    Runs window by window: the memory is the input's columns and one
    window, whatever the length. The plots of a pattern longer than 4000
    samples draw each of 4000 buckets' extremes (the envelope of every
    line), not every sample.
    """
    from gaitfix.cli.paths import Use, check_outputs, given, plot_outputs, robot_inputs
    from gaitfix.io.atomic import publication
    from gaitfix.kinematics.com_input import load_pattern
    from gaitfix.model import load_robot
    from gaitfix.reporting.plots import REPORT_PLOTS
    from gaitfix.reporting.stream import stream_report
    from gaitfix.reporting.table import format_report

    check_outputs([Use("PATTERN", pattern_path), *robot_inputs(robot_path)],
                  [*given(("--json", json_path)), *plot_outputs("--plots", plots_dir, REPORT_PLOTS),
                   *given(("--html", html_path))])
    robot = load_robot(robot_path)
    pattern = load_pattern(pattern_path, robot)
    result = stream_report(pattern, robot, min_force=min_force, plots=bool(plots_dir or html_path))
    with publication():  # the JSON, the plots and the HTML: all of them or none
        if json_path:
            from gaitfix.io.schema import validate

            validate(result.summary, "report")
            write_json(json_path, result.summary)
        if plots_dir or html_path:
            from gaitfix.reporting.html import write_report_html
            from gaitfix.reporting.plots import report_plots, write_plots

            plots = report_plots(result.plot_pattern, result.plot_report, robot)
            if plots_dir:
                write_plots(plots, plots_dir)
            if html_path:
                write_report_html(html_path, pattern_path, result.plot_pattern, result.plot_report, robot,
                                  given_options(), plots=plots)
    click.echo(format_report(result.summary))
    if fail_above is not None and result.max_error_mm > fail_above:
        raise CheckFailed(f"max ZMP error {result.max_error_mm:.2f} mm exceeds --fail-above {fail_above:g} mm")
    limits = result.summary["joint_limits"]
    if "effort" in fail_on and limits["effort_violations"]:
        raise CheckFailed(f"--fail-on effort: {limits['effort_violations']} samples × joints above their URDF effort; "
                          f"worst {limits['worst_effort_joint']} at t={limits['t_worst_effort_s']:.3f} s, "
                          f"|τ| {limits['worst_effort_ratio']:.3f} × its effort")
