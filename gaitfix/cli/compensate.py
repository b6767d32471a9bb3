"""``gaitfix compensate``: knee, FF and FB compensation of gait patterns."""

from __future__ import annotations

import click

from gaitfix.cli.common import given_options, robot_option, write_json


@click.command()
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@robot_option
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Output pattern (one INPUT); its extension picks the format.")
@click.option("--out-dir", type=click.Path(file_okay=False), help="Folder for the outputs (keeping the input names).")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Write every stage's report as JSON here (one INPUT).")
@click.option("--joints", is_flag=True, help="Add a q_<joint> column for every actuated joint.")
@click.option("--plots", "plots_dir", type=click.Path(file_okay=False),
              help="Write PNG plots (error per stage, model states, moment and force, ZMP from above) here.")
@click.option("--html", "html_path", type=click.Path(dir_okay=False),
              help="Write a self-contained HTML report (stage table, reports, plots, input hashes, options) here; "
                   "with several INPUTs one per input, named FILE's stem + input name + .html "
                   "(--html r.html a.csv b.mcap: r.a.csv.html, r.b.mcap.html).")
@click.option("--knee", type=click.Choice(["on", "off"]), default="on", show_default=True,
              help="Knee bending compensation before FF (Sec. V).")
@click.option("--ff", type=click.Choice(["ff1", "ff2", "ff3", "off"]), default="ff3", show_default=True,
              help="Feedforward variant (Takenaka 2009, Sec. IV A-C).")
@click.option("--fb", type=click.Choice(["on", "off"]), default="on", show_default=True,
              help="Feedback stage (Sec. IV E).")
@click.option("--refine", is_flag=True,
              help="Offline: non-causal passes on the residual that also give back ZMP shift.")
def compensate(inputs, robot_path, output, out_dir, report_path, joints, plots_dir, html_path, knee, ff, fb, refine):
    """Compensate gait patterns for the dynamics error of the robot's URDF model.

    Runs the knee compensation, FF (default FF-3, with friction and
    support-polygon limits), then FB,
    and writes the modified pattern: zmp_x/zmp_y hold the modified desired
    ZMP, zmp0_* the input's, plus mdfd_*, pend_*, wheel_* columns. Prints the
    before/after table. Exit 3 when a compensation model diverges (no pattern
    is written; --report, --plots and --html still are, up to that time).
    """
    from pathlib import Path

    from gaitfix.errors import DivergenceError, InputError

    if (output is None) == (out_dir is None):
        raise InputError("give either -o OUTPUT (one input) or --out-dir DIR")
    if output is not None and len(inputs) > 1:
        raise InputError(f"-o takes one input, got {len(inputs)}; use --out-dir for several")
    if report_path is not None and len(inputs) > 1:
        raise InputError("--report takes one input; use one command per input")
    from gaitfix.compensation.pipeline import compensate as run_compensation
    from gaitfix.compensation.pipeline import output_pattern
    from gaitfix.io import read_pattern, write_pattern
    from gaitfix.reporting.html import write_compensation_html
    from gaitfix.reporting.table import format_stages
    from gaitfix.robot import load_robot

    robot = load_robot(robot_path)
    for source in inputs:
        pattern = read_pattern(source)
        target = Path(output) if output else Path(out_dir) / Path(source).name
        try:
            result = run_compensation(pattern, robot, ff=ff, fb=fb == "on", refine=refine, knee=knee == "on")
        except DivergenceError as error:
            if report_path and getattr(error, "summary", None):
                write_json(report_path, error.summary)
            if plots_dir and getattr(error, "result", None):
                _plot(error.result, robot, plots_dir, source, len(inputs))
            if html_path and getattr(error, "result", None):
                write_compensation_html(html_path, source, len(inputs), error.result, robot, given_options(),
                                        summary=error.summary)
            raise
        target.parent.mkdir(parents=True, exist_ok=True)
        write_pattern(output_pattern(result, robot, joints=joints), target,
                      metadata={"robot": robot.name, "options": result.options, "padded_s": result.padded_s})
        if report_path:
            write_json(report_path, result.summary())
        if plots_dir:
            _plot(result, robot, plots_dir, source, len(inputs))
        if html_path:
            write_compensation_html(html_path, source, len(inputs), result, robot, given_options())
        click.echo(f"{source} -> {target}")
        click.echo(format_stages(result.summary()))


def _plot(result, robot, plots_dir: str, source: str, count: int) -> None:
    """Plots of one compensation; in a sub-folder per input when there are several."""
    from pathlib import Path

    from gaitfix.reporting.plots import plot_compensation

    folder = Path(plots_dir) / Path(source).stem if count > 1 else Path(plots_dir)
    plot_compensation(result, robot, folder)
