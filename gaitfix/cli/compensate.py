"""``gaitfix compensate``: knee, FF and FB compensation of gait patterns."""

from __future__ import annotations

import sys
from dataclasses import replace

import click

from gaitfix.cli.common import given_options, no_visuals_option, robot_option
from gaitfix.compensation.options import FF_VARIANTS, PATTERN_MODELS, Options


@click.command()
@click.argument("inputs", metavar="INPUT...", nargs=-1, required=True, type=click.Path(dir_okay=False))
@robot_option
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Output pattern (one INPUT); its extension picks the format.")
@click.option("--out-dir", type=click.Path(file_okay=False),
              help="Folder for the outputs (keeping the input file names) and their reports (NAME.report.json); "
                   "prints one summary table, exit code of the worst failure.")
@click.option("--jobs", "workers", type=click.IntRange(min=1), default=1, show_default=True, metavar="N",
              help="With --out-dir: compensate N files at a time, in worker processes (1: in this process).")
@click.option("--scheduler", metavar="ADDR", envvar="DASK_SCHEDULER_ADDRESS", show_envvar=True,
              help="With --out-dir: run the files on the Dask cluster of this scheduler (tcp://HOST:PORT; needs "
                   "pip install 'gaitfix[cluster]'). From the environment it applies unless --jobs or --cluster is "
                   "given.")
@click.option("--cluster", metavar="local:N",
              help="With --out-dir: run the files on a Dask cluster of N worker processes started on this machine.")
@click.option("--shared-fs", is_flag=True,
              help="With --scheduler or --cluster: the workers read the inputs and robot and write the outputs at "
                   "their paths (a filesystem they share with this machine) instead of receiving and returning "
                   "the bytes; for inputs above 256 MiB.")
@click.option("--report-dir", type=click.Path(file_okay=False),
              help="With --out-dir: write the reports (NAME.report.json) here instead of the --out-dir folder.")
@click.option("--quiet", is_flag=True, help="With --out-dir: no progress bar (there is none when stderr is not a terminal).")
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
@click.option("--pattern-model", type=click.Choice(PATTERN_MODELS), default=None,
              help="The approximate model that made the pattern, so what the knee stage compensates: telescopic "
                   "(the paper's), whole-body (body from a whole-body IK, exact CoM: nothing), auto (telescopic if "
                   "it does not raise the ZMP error, else nothing). Default: the robot config's "
                   "[compensation] pattern_model, else auto.")
@click.option("--ff", type=click.Choice(FF_VARIANTS), default="ff3", show_default=True,
              help="Feedforward variant (Takenaka 2009, Sec. IV A-C).")
@click.option("--fb", type=click.Choice(["on", "off"]), default="on", show_default=True,
              help="Feedback stage (Sec. IV E).")
@click.option("--refine", is_flag=True,
              help="Offline: non-causal passes on the residual that also give back ZMP shift.")
@no_visuals_option
def compensate(inputs, robot_path, output, out_dir, workers, scheduler, cluster, shared_fs, report_dir, quiet, report_path,
               joints, plots_dir, html_path, knee, pattern_model, ff, fb, refine, no_visuals):
    """Compensate gait patterns for the dynamics error of the robot's URDF model.

    Runs the knee compensation, FF (default FF-3, with friction and
    support-polygon limits), then FB,
    and writes the modified pattern: zmp_x/zmp_y hold the modified desired
    ZMP, zmp0_* the input's, plus mdfd_*, pend_*, wheel_* columns. Prints the
    before/after table. Exit 3 when a compensation model diverges (no pattern
    is written; --report, --plots and --html still are, up to that time).

    With --out-dir, every INPUT (--jobs N at a time, or on a Dask cluster:
    --scheduler ADDR, --cluster local:N) goes to DIR under its file name
    with its report beside it (NAME.report.json, or in --report-dir); a
    failing file does not stop the others. Prints one summary table; the exit code is the
    worst failure's. INPUTs giving the CoM (com_x, com_y, com_z) instead of
    the root position are converted with the robot's rest offset.
    """
    from gaitfix.errors import InputError

    if (output is None) == (out_dir is None):
        raise InputError("give either -o OUTPUT (one input) or --out-dir DIR")
    if output is not None and len(inputs) > 1:
        raise InputError(f"-o takes one input, got {len(inputs)}; use --out-dir for several")
    if report_path is not None and len(inputs) > 1:
        raise InputError("--report takes one input; with --out-dir every report is written as DIR/NAME.report.json")
    scheduler = _scheduler(scheduler, output is not None or cluster is not None)
    if output is not None:
        for name, value in (("--scheduler", scheduler), ("--cluster", cluster), ("--report-dir", report_dir),
                            ("--shared-fs", shared_fs or None)):
            if value is not None:
                raise InputError(f"{name} is for --out-dir batches; with -o one file runs here")
    from gaitfix.cli.batch import Job, compensate_file, plan_jobs
    from gaitfix.cli.paths import Use, check_outputs, robot_inputs
    from gaitfix.model import load_robot

    given = given_options() if html_path else {}
    if output is None:
        jobs = plan_jobs(inputs, out_dir, robot_path, Options(), joints, report_path, plots_dir, html_path, given,
                         report_dir)
    else:
        jobs = [Job(inputs[0], output, robot_path, Options(), joints, report_path, plots_dir, html_path, given=given)]
    report_option = "--report" if report_path else "--report-dir" if report_dir else "--out-dir"
    check_outputs([*(Use("INPUT", source) for source in inputs), *robot_inputs(robot_path)],
                  [use for job in jobs for use in _outputs(job, "-o" if output else "--out-dir", report_option)])
    robot = load_robot(robot_path)
    options = Options(ff=ff, fb=fb == "on", refine=refine, knee=knee == "on",
                      pattern_model=pattern_model if knee == "on" else None)  # None: the robot config's
    jobs = [replace(job, options=options, visuals=not no_visuals) for job in jobs]
    if output is None:
        from gaitfix.cli.executors import open_executor

        with open_executor(jobs, workers, robot, robot_path, scheduler, cluster, shared_fs) as executor:
            _batch(jobs, executor, quiet)
        return
    from gaitfix.compensation.actuator_bound import check_actuators
    from gaitfix.reporting.table import format_stages

    result = compensate_file(jobs[0], robot)
    click.echo(f"{inputs[0]} -> {output}")
    summary = result.summary()
    click.echo(format_stages(summary))
    check_actuators(summary)


def _outputs(job, target_option: str, report_option: str) -> list:
    """Every file ``job`` writes, with the option naming it (pattern, report, each plot, HTML)."""
    from gaitfix.cli.paths import given, plot_outputs
    from gaitfix.reporting.html import html_path
    from gaitfix.reporting.plots import COMPENSATION_PLOTS

    html = job.html if job.html is None or job.html_count == 1 else html_path(job.html, job.source, job.html_count)
    return [*given((target_option, job.target), (report_option, job.report)),
            *plot_outputs("--plots", job.plots, COMPENSATION_PLOTS), *given(("--html", html))]


def _stderr_is_terminal() -> bool:
    """Whether stderr is a terminal (the progress bar shows only there)."""
    return sys.stderr.isatty()


def _scheduler(scheduler: str | None, overridden: bool) -> str | None:
    """``--scheduler``'s address; one from DASK_SCHEDULER_ADDRESS only when ``overridden`` is false (no -o, no
    --cluster) and --jobs was not given."""
    from click.core import ParameterSource

    ctx = click.get_current_context()
    if ctx.get_parameter_source("scheduler") is ParameterSource.ENVIRONMENT:
        if overridden or ctx.get_parameter_source("workers") is not ParameterSource.DEFAULT or not scheduler:
            return None
    return scheduler


def _batch(jobs, executor, quiet: bool) -> None:
    """Run the jobs with a progress bar on stderr, print each failure and the summary table, exit with the worst code."""
    from gaitfix.cli.batch import worst_exit_code
    from gaitfix.cli.executors import run_jobs
    from gaitfix.cli.progress import BatchProgress
    from gaitfix.reporting.table import format_batch

    with BatchProgress(len(jobs), hidden=quiet or not _stderr_is_terminal()) as progress:
        results = run_jobs(jobs, executor, on_done=progress.update)
    for result in results:
        if result.exit_code:
            click.echo(f"gaitfix: {result.message}", err=True)
    click.echo(format_batch(results))
    worst = worst_exit_code(results)
    if worst:
        click.get_current_context().exit(worst)
