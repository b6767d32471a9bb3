"""Compensating many pattern files: one job per file, in worker processes, one result record each.

``gaitfix compensate a.csv b.mcap --out-dir DIR --jobs N`` plans one :class:`Job`
per input (:func:`plan_jobs`: ``DIR/<input file name>`` and the report
``DIR/<NAME>.report.json``), runs them (:func:`gaitfix.cli.executors.run_jobs`: in
this process, in ``spawn``-ed processes or on a Dask cluster, each worker loading
the robot once) and gets a :class:`FileResult` per input, in input order. A failing file
does not stop the others; its record holds the exit code it would have had
alone (2 bad input, 3 diverged, 4 internal error) and the one-line message.
Every file is compensated by the same :func:`compensate_file` a single-file
run uses, so the outputs are the same bytes.
"""

from __future__ import annotations

import signal
import time
import traceback
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from gaitfix.compensation.actuator_bound import check_actuators
from gaitfix.compensation.options import Options
from gaitfix.errors import DivergenceError, GaitfixError, InputError

DONE, INTERNAL_ERROR = 0, 4
STATUS = {0: "done", 1: "check failed", 2: "bad input", 3: "diverged", 4: "internal error"}
"""Exit code to the word the summary table shows."""


@dataclass(frozen=True)
class Job:
    """One input file to compensate, and where its results go (picklable, for worker processes).

    Attributes:
        source: Input pattern file.
        target: Output pattern file (its extension picks the format).
        robot: Robot config TOML path (each worker process loads it once).
        options: The stages to run (:class:`~gaitfix.compensation.options.Options`).
        joints: Add a ``q_<joint>`` column per actuated joint.
        report: Report JSON file, or None.
        plots: Folder for the PNG plots, or None.
        html: The command's ``--html`` FILE, or None; with ``html_count`` inputs it names one
            file per input (:func:`gaitfix.reporting.html.write_compensation_html`).
        html_count: Number of inputs of the command.
        given: The command's options as the user gave them, for the HTML report.
        visuals: An MCAP output carries the visual channels (:mod:`gaitfix.visuals.channels`).
    """

    source: str
    target: str
    robot: str
    options: Options
    joints: bool = False
    report: str | None = None
    plots: str | None = None
    html: str | None = None
    html_count: int = 1
    given: dict = field(default_factory=dict)
    visuals: bool = True


@dataclass(frozen=True)
class FileResult:
    """What became of one :class:`Job`.

    Attributes:
        source: Input pattern file.
        target: Output pattern file (not written unless ``exit_code`` is 0).
        exit_code: 0 done, 2 bad input (or its worker killed), 3 diverged, 4 internal error.
        message: The one-line error ('' when done).
        before: (max, RMS) ZMP error of the input [mm], or None if not measured.
        after: (max, RMS) ZMP error of the output [mm], or None if none was written.
        seconds: Wall time of the job [s].
        killed: Its worker process was killed by a signal from outside, on every attempt (:func:`lost_result`).
        samples: Samples of the input, or None if it was not read (for the progress bar's samples per second).
    """

    source: str
    target: str
    exit_code: int
    message: str
    before: tuple[float, float] | None
    after: tuple[float, float] | None
    seconds: float
    killed: bool = False
    samples: int | None = None

    @property
    def status(self) -> str:
        """``"done"``, ``"bad input"``, ``"diverged"``, ``"internal error"`` or ``"killed"`` (:func:`lost_result`)."""
        return "killed" if self.killed else STATUS.get(self.exit_code, f"exit {self.exit_code}")


def output_names(sources: Sequence[str]) -> list[str]:
    """Per input the NAME of its report (``NAME.report.json``) and plot folder: the file's stem,
    or its whole file name when another input has the same stem (``walk.csv``, ``walk.mcap``)."""
    stems = Counter(Path(s).stem for s in sources)
    return [Path(s).stem if stems[Path(s).stem] == 1 else Path(s).name for s in sources]


def plan_jobs(sources: Sequence[str], out_dir: str, robot: str, options: Options, joints: bool = False,
              report: str | None = None, plots: str | None = None, html: str | None = None,
              given: dict | None = None, report_dir: str | None = None) -> list[Job]:
    """One job per input: ``out_dir/<file name>``, report ``out_dir/<NAME>.report.json`` (``report_dir/…`` if
    given; ``report`` for one input), plots in ``plots/<NAME>`` (``plots`` itself for one input); NAME from :func:`output_names`.

    Raises:
        InputError: two inputs with the same file name (an output replacing an input, or another output:
            :func:`gaitfix.io.outputs.check_outputs`, the command's).
    """
    seen: dict[str, str] = {}
    for source in sources:
        name = Path(source).name
        if name in seen:
            raise InputError(f"{seen[name]} and {source} both have the file name {name}, so both would be "
                             f"written to {Path(out_dir) / name}; rename one or give them separate --out-dir runs")
        seen[name] = source
    names = output_names(sources)
    return [Job(source=source, target=str(Path(out_dir) / Path(source).name), robot=robot, options=options,
                joints=joints, report=report or str(Path(report_dir or out_dir) / f"{name}.report.json"),
                plots=None if plots is None else str(Path(plots) / name if len(sources) > 1 else Path(plots)),
                html=html, html_count=len(sources), given=given or {})
            for source, name in zip(sources, names)]


def compensate_file(job: Job, robot):
    """Read, compensate and write one file with its report, plots and HTML; returns the
    :class:`~gaitfix.compensation.stages.Compensation`.

    The outputs are published together at the end (:func:`gaitfix.io.atomic.publication`), or none on
    any error. On divergence the report, plots and HTML are published up to that time, no pattern.

    Raises:
        GaitfixError: as ``gaitfix compensate`` (InputError, DivergenceError, ...).
    """
    from gaitfix.cli.common import write_json
    from gaitfix.io.atomic import publication
    from gaitfix.kinematics.com_input import load_pattern

    pattern = load_pattern(job.source, robot)
    with publication() as outputs:  # the file's pattern, report, plots and HTML: all of them or none
        try:
            result = (_compensate_in_windows if in_windows(job) else _compensate_whole)(job, robot, pattern)
        except DivergenceError as error:
            _side_outputs(job, robot, getattr(error, "result", None), getattr(error, "summary", None))
            outputs.commit()  # a divergence's complete outputs: published, then the error
            raise
        if job.report:
            write_json(job.report, result.summary())
        _side_outputs(job, robot, result, None)
    return result


def in_windows(job: Job) -> bool:
    """Whether the job runs window by window, writing its output as it goes (bounded memory, any length):
    unless it refines (not causal) or draws plots or HTML (they need every sample)."""
    return not (job.options.refine or job.plots or job.html)


def _metadata(robot, result) -> dict:
    """The output's MCAP metadata entries."""
    return {"robot": robot.name, "options": result.options, "padded_s": result.padded_s}


def _compensate_whole(job: Job, robot, pattern):
    """:func:`~gaitfix.compensation.pipeline.compensate` of the job, its output written at the end."""
    from gaitfix.compensation.pipeline import compensate, output_pattern
    from gaitfix.visuals.channels import write_visual_pattern

    result = compensate(pattern, robot, job.options)
    write_visual_pattern(output_pattern(result, robot, joints=job.joints), job.target, robot,
                         _metadata(robot, result), job.visuals, result.output.dynamics, result.summary())
    return result


def _compensate_in_windows(job: Job, robot, pattern):
    """:func:`~gaitfix.compensation.windows.compensate_windows` of the job, its output rows written as they come."""
    from gaitfix.compensation.pipeline import with_joint_columns
    from gaitfix.compensation.windows import compensate_windows
    from gaitfix.timing import section
    from gaitfix.visuals.channels import open_visual_writer

    with open_visual_writer(job.target, robot, visuals=job.visuals) as writer:
        def write(rows, dynamics) -> None:
            with section("write"):
                writer.write(with_joint_columns(rows, robot, dynamics.q) if job.joints else rows, dynamics)

        result = compensate_windows(pattern, robot, write, job.options)
        writer.metadata.update(_metadata(robot, result))
        writer.add_stages(result.summary())
    return result


def _side_outputs(job: Job, robot, result, diverged: dict | None) -> None:
    """Plots and HTML of a (possibly diverged) compensation; the report JSON too when it diverged."""
    if diverged is not None and job.report:
        from gaitfix.cli.common import write_json

        write_json(job.report, diverged)
    if result is None:
        return
    if job.plots:
        from gaitfix.reporting.plots import plot_compensation

        plot_compensation(result, robot, job.plots)
    if job.html:
        from gaitfix.reporting.html import write_compensation_html

        write_compensation_html(job.html, job.source, job.html_count, result, robot, job.given, summary=diverged)


@lru_cache(maxsize=4)
def _robot(path: str):
    """The robot of a config, loaded once per process."""
    from gaitfix.model import load_robot

    return load_robot(path)


def _errors(summary: dict, stage: str) -> tuple[float, float]:
    """(max, RMS) ZMP error [mm] of a stage (or ``"output"``) of a compensation's JSON object."""
    error = summary[stage]["zmp_error"] if stage == "output" else summary["stages"][stage]["zmp_error"]
    return error["max_mm"], error["rms_mm"]


def run_job(job: Job, robot=None) -> FileResult:
    """Run one job, turning every failure into the record's exit code and message (the worker function).

    Args:
        job: The job.
        robot: Its robot if already loaded in this process (else loaded from ``job.robot`` once).
    """
    started = time.perf_counter()
    before = after = samples = None
    code, message = DONE, ""
    try:
        summary = compensate_file(job, robot or _robot(job.robot)).summary()
        before, after = _errors(summary, "input"), _errors(summary, "output")
        samples = summary["stages"]["input"]["samples"]
        check_actuators(summary)  # exit 1 as a single file's run: the output asks the motors for more
    except GaitfixError as error:
        code, message = error.exit_code, str(error)
        summary = getattr(error, "summary", None)
        if summary and "input" in summary.get("stages", {}):
            before, samples = _errors(summary, "input"), summary["stages"]["input"]["samples"]
    except Exception as error:  # a bug: the others go on; the record keeps the last frame
        where = traceback.extract_tb(error.__traceback__)[-1]
        code = INTERNAL_ERROR
        message = (f"internal error (a bug; run this file alone for the traceback): {type(error).__name__}: "
                   f"{error} ({Path(where.filename).name}:{where.lineno})")
    if not message.startswith(job.source):
        message = f"{job.source}: {message}" if message else ""
    return FileResult(job.source, job.target, code, message, before, after, time.perf_counter() - started,
                      samples=samples)


KILLED = 2
"""Exit code of a file whose worker was killed by a signal from outside (SIGKILL, SIGTERM, ...): not a bug of
gaitfix, nor its input's fault; like a full disk, the environment's (memory: fewer ``--jobs``)."""
CRASH_SIGNALS = {signal.SIGSEGV, signal.SIGBUS, signal.SIGABRT, signal.SIGFPE, signal.SIGILL}
"""Signals a process sends itself when its code is broken: a worker dying of one is an internal error."""


def lost_result(job: Job, lost) -> FileResult:
    """The record of a job whose worker died on both attempts (:class:`gaitfix.cli.pool.WorkerLost`): exit
    :data:`KILLED`, status ``killed``, for a signal from outside; an internal error for a crash or an exit."""
    if lost.signal is not None and lost.signal not in CRASH_SIGNALS:
        hint = " (as the out-of-memory killer does: try fewer --jobs)" if lost.signal == signal.SIGKILL else ""
        return FileResult(job.source, job.target, KILLED, f"{job.source}: worker {lost.cause}, also when run again "
                          f"alone{hint}", None, None, 0.0, killed=True)
    return FileResult(job.source, job.target, INTERNAL_ERROR, f"{job.source}: internal error (a bug; run this file "
                      f"alone for the traceback): worker {lost.cause}, also when run again", None, None, 0.0)


def worst_exit_code(results: Sequence[FileResult]) -> int:
    """The highest exit code of the results (0 when all are done)."""
    return max((r.exit_code for r in results), default=DONE)
