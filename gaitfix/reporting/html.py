"""One self-contained HTML file per report or compensation (``--html FILE``).

The file opens offline in any browser: the plots are embedded as base64 PNG
(``data:`` URIs), the style is inline, there are no scripts and no external
references. It holds what the text tables hold (:mod:`gaitfix.reporting.table`,
as HTML tables), the plots of :mod:`gaitfix.reporting.plots`, and where the
numbers come from: the input files' names and SHA-256 hashes, the robot's name
and its config and URDF files with their hashes, the gaitfix version and the
options of the command. No date is written, so the same inputs give the same
file byte for byte.
"""

from __future__ import annotations

import base64
import hashlib
import json
from dataclasses import dataclass
from html import escape
from pathlib import Path

from gaitfix import __version__
from gaitfix.io.atomic import atomic_write
from gaitfix.reporting.plots import Plot
from gaitfix.reporting.table import STAGE_HEADER, padding_note, report_rows, stage_rows

STYLE = """
body { font-family: sans-serif; color: #222; margin: 1.5em; }
main { max-width: 1000px; margin: auto; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
code { font-size: 0.95em; word-break: break-all; }
figure { margin: 0 0 1.5em; }
figure img { display: block; width: 100%; height: auto; }
figcaption { font-size: 0.9em; color: #555; }
.diverged { border: 2px solid #c00; padding: 0.5em; background: #fee; }
"""


@dataclass(frozen=True)
class Provenance:
    """Where a report's numbers come from.

    Attributes:
        inputs: ``(file name, SHA-256 hex digest)`` per input pattern file.
        robot: The robot's name.
        robot_files: ``(role, file name, SHA-256 hex digest)`` of the robot config and its URDF.
        version: The gaitfix version.
        options: The command's options, name to value as given.
    """

    inputs: tuple[tuple[str, str], ...]
    robot: str
    robot_files: tuple[tuple[str, str, str], ...]
    version: str
    options: dict


def sha256_file(path) -> str:
    """The SHA-256 hex digest of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def provenance(sources, robot, options: dict) -> Provenance:
    """The :class:`Provenance` of a run on the pattern files ``sources`` with ``robot``."""
    config = robot.config
    return Provenance(
        inputs=tuple((Path(s).name, sha256_file(s)) for s in sources),
        robot=robot.name,
        robot_files=(("config", Path(config.source).name, sha256_file(config.source)),
                     ("URDF", Path(config.urdf).name, sha256_file(config.urdf))),
        version=__version__,
        options=dict(options),
    )


def _table(header, rows, numeric_from: int | None = None) -> str:
    """An HTML table; cells of columns from ``numeric_from`` on are right-aligned."""
    head = "".join(f"<th>{escape(cell)}</th>" for cell in header)
    body = []
    for row in rows:
        cells = "".join(f'<td class="num">{escape(cell)}</td>' if numeric_from is not None and i >= numeric_from
                        else f"<td>{escape(cell)}</td>" for i, cell in enumerate(row))
        body.append(f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _option_text(value) -> str:
    return value if isinstance(value, str) else json.dumps(list(value) if isinstance(value, tuple) else value)


def _provenance_section(source: Provenance) -> str:
    files = [("input", name, digest) for name, digest in source.inputs] + list(source.robot_files)
    options = [(name, _option_text(value)) for name, value in source.options.items()]
    return (f"<h2>Inputs</h2><p>gaitfix {escape(source.version)}, robot <b>{escape(source.robot)}</b></p>"
            + _table(("file", "name", "SHA-256"), files)
            + "<h2>Options</h2>" + _table(("option", "value"), options))


def _plots_section(plots: list[Plot]) -> str:
    figures = []
    for plot in plots:
        data = base64.b64encode(plot.png).decode("ascii")
        figures.append(f'<figure id="plot-{escape(plot.name)}"><img src="data:image/png;base64,{data}" '
                       f'alt="{escape(plot.title)}"><figcaption>{escape(plot.name)}.png: {escape(plot.title)}'
                       "</figcaption></figure>")
    return "<h2>Plots</h2>" + "".join(figures) if figures else ""


def _report_table(summary: dict) -> str:
    return _table(("section", "value"), report_rows(summary))


def document(title: str, body: str, source: Provenance) -> str:
    """A whole HTML page: ``title``, then ``body`` (HTML), then the provenance."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head>"
            f"<body><main><h1>{escape(title)}</h1>{body}{_provenance_section(source)}</main></body></html>\n")


def report_html(summary: dict, plots: list[Plot], source: Provenance) -> str:
    """The page of one pattern's report (``gaitfix report``)."""
    body = "<h2>Report</h2>" + _report_table(summary) + _plots_section(plots)
    return document(f"gaitfix report: {summary['pattern']} on {summary['robot']}", body, source)


def compensation_html(summary: dict, plots: list[Plot], source: Provenance) -> str:
    """The page of one compensation (``gaitfix compensate``): stage table, each stage's report, plots.

    A ``diverged`` key in ``summary`` (the divergence report) is shown first.
    """
    body = []
    if "diverged" in summary:
        body.append(f'<p class="diverged">Diverged: {escape(summary["diverged"]["message"])} '
                    "(no pattern written; the stages up to that time follow)</p>")
    body.append("<h2>Stages</h2>" + _table(STAGE_HEADER, stage_rows(summary), numeric_from=1))
    note = padding_note(summary)
    if note:
        body.append(f"<p>{escape(note)}</p>")
    last = list(summary["stages"])[-1]
    for name, stage in summary["stages"].items():
        label = f"{name} (output)" if name == last else name
        body.append(f"<details{' open' if name == last else ''}><summary>Report of stage {escape(label)}</summary>"
                    f"{_report_table(stage)}</details>")
    body.append(_plots_section(plots))
    pattern = summary["stages"]["input"]["pattern"]
    return document(f"gaitfix compensate: {pattern} on {summary['output']['robot']}", "".join(body), source)


def html_path(target, source, count: int) -> Path:
    """Where ``--html target`` writes the page of input ``source`` among ``count`` inputs.

    One input: ``target`` itself. Several: one page per input, the input's file name
    inserted before the suffix (``out/report.html`` and ``walk.csv`` give ``out/report.walk.csv.html``).
    """
    target = Path(target)
    if count == 1:
        return target
    return target.with_name(f"{target.stem}.{Path(source).name}{target.suffix or '.html'}")


def write_html(path, text: str) -> Path:
    """Write the page atomically, creating its folder; returns the path.

    Raises:
        InputError: the path cannot be written.
    """
    path = Path(path)
    with atomic_write(path) as stream:
        stream.write(text)
    return path


def write_report_html(path, pattern_path, pattern, result, robot, options: dict, plots=None) -> Path:
    """Write the page of ``gaitfix report`` (``plots`` default: :func:`~gaitfix.reporting.plots.report_plots`)."""
    from gaitfix.reporting.plots import report_plots

    plots = report_plots(pattern, result, robot) if plots is None else plots
    return write_html(path, report_html(result.summary, plots, provenance([pattern_path], robot, options)))


def write_compensation_html(target, source, count: int, result, robot, options: dict, summary=None) -> Path:
    """Write the page of one input of ``gaitfix compensate`` to :func:`html_path`.

    ``summary`` defaults to ``result.summary()``; on divergence pass the error's summary.
    """
    from gaitfix.reporting.plots import compensation_plots

    summary = result.summary() if summary is None else summary
    page = compensation_html(summary, compensation_plots(result, robot), provenance([source], robot, options))
    return write_html(html_path(target, source, count), page)
