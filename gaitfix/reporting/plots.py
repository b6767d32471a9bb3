"""PNG plots of a report or a compensation, like the paper's figures (matplotlib, Agg backend, no display).

- ``zmp_error``: equivalent ZMP error over time per stage (Takenaka 2009, Fig. 14).
- ``models``: pendulum displacement and flywheel inclination per plane (Fig. 15; compensation only).
- ``moment_force``: moment error about the desired ZMP, and the detailed model's horizontal force
  against the friction bound ``μ F_z`` (Fig. 16).
- ``zmp_top``: desired and detailed-model ZMP over the soles in contact, from above.
- ``joint_effort``: each joint's ``|τ| / effort`` over time (report only; :func:`joint_effort_plot`).
- ``stair_profile``: the ground profile, only when a sole in contact is off z = 0 (stairs, slopes, a
  raised floor): each contact phase's sole from the side (height against x, as it touches down) with the
  swing soles' paths and the desired ZMP's height, and the soles' heights over time.

Double support (grey) and flight (blue) are shaded on the time axes. Errors, moments and the
detailed-model ZMP are drawn where the report considers them (a foot in contact, ``F_z`` above
the report's threshold) and the moment wherever a foot is in contact: elsewhere they divide by a
small or no ``F_z`` and say nothing (gaps in the lines).

Figures are rendered to :class:`Plot` (PNG bytes) so that the HTML report embeds the same
images that ``--plots`` writes.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitfix.dynamics.support import sole_corners_world
from gaitfix.io.atomic import atomic_write
from gaitfix.reporting.joint_limits import JointLimits

DPI = 110

REPORT_PLOTS = ("zmp_error", "moment_force", "zmp_top", "joint_effort", "stair_profile")
"""The names of :func:`report_plots`, in order (``--plots`` of ``gaitfix report`` writes NAME.png each; the last
only off level ground at z = 0, :func:`off_the_floor`)."""
COMPENSATION_PLOTS = ("zmp_error", "models", "moment_force", "zmp_top", "stair_profile")
"""The names of :func:`compensation_plots`, in order (the last only off level ground at z = 0)."""
FLOOR_TOLERANCE = 0.002
"""[m] Soles in contact whose corners are all this close to z = 0 stand on the flat floor (no stair profile)."""


def plot_path(folder, name: str) -> Path:
    """Where :func:`write_plots` writes the plot ``name``: ``folder/name.png``."""
    return Path(folder) / f"{name}.png"


@dataclass(frozen=True)
class Plot:
    """One rendered figure.

    Attributes:
        name: File stem (``zmp_error``, ``models``, ``moment_force``, ``zmp_top``).
        title: The figure's title, also its caption in the HTML report.
        png: The PNG file's bytes.
    """

    name: str
    title: str
    png: bytes


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def shade_phases(ax, pattern) -> None:
    """Shade double support (grey) and flight (blue) on a time axis: each phase from its first sample's
    time to its last's, all the phases of a kind one artist (a long pattern has thousands)."""
    t = pattern.t
    left, right = pattern.foot("left").contact, pattern.foot("right").contact
    for mask, color, label in ((left & right, "0.85", "double support"), (~left & ~right, "#cfe3ff", "flight")):
        if np.count_nonzero(mask[1:] & mask[:-1]):  # a phase of one sample has no width
            ax.fill_between(t, 0, 1, where=mask, color=color, lw=0, zorder=0, label=label,
                            transform=ax.get_xaxis_transform())


def render(plt, fig, name: str, title: str, tight: bool = False) -> Plot:
    """The figure as a :class:`Plot` (closing it); ``tight`` crops it to what is drawn."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, bbox_inches="tight" if tight else None)
    plt.close(fig)
    return Plot(name, title, buffer.getvalue())


def _time_plot(plt, fig, ax, pattern, ylabels, name: str, title: str, legend_all: bool = True) -> Plot:
    """Label, shade and grid the time axes ``ax``, then render the figure."""
    for i, (axis, label) in enumerate(zip(ax, ylabels)):
        shade_phases(axis, pattern)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        if legend_all or i == 0:
            axis.legend(loc="upper right", fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    return render(plt, fig, name, title)


def considered_error(report) -> np.ndarray:
    """A report's equivalent ZMP error [m], shape (N, 2), NaN outside its considered samples."""
    return np.where(report.considered[:, None], report.dynamics.zmp_error, np.nan)


def zmp_error_plot(stages: dict, shade, title: str) -> Plot:
    """Equivalent ZMP error x and y [mm] over time, one line per ``{label: (pattern, report)}``.

    ``shade`` is the pattern whose phases are shaded (the longest one).
    """
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for label, (pattern, report) in stages.items():
        for axis, column in zip(ax, considered_error(report).T * 1e3):
            axis.plot(pattern.t, column, lw=1, label=label)
    return _time_plot(plt, fig, ax, shade, ("ZMP error x (forward) [mm]", "ZMP error y (left) [mm]"),
                      "zmp_error", title, legend_all=False)


def models_plot(pattern, modification) -> Plot:
    """Pendulum displacement [mm] and flywheel inclination [mrad] per plane over time."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for j, plane in enumerate(("sagittal", "lateral")):
        ax[0].plot(pattern.t, modification.pendulum[:, j] * 1e3, lw=1, label=plane)
        ax[1].plot(pattern.t, modification.flywheel[:, j] * 1e3, lw=1, label=plane)
    return _time_plot(plt, fig, ax, pattern, ("pendulum x_p [mm]", "flywheel θ_w [mrad]"), "models",
                      "Compensation model states (total over stages)")


def moment_force_plot(stages: dict, shade, mu: float) -> Plot:
    """|M_xy| about the desired ZMP [N·m] in contact, and |F_xy| against ``μ F_z`` [N], per
    ``{label: (pattern, report)}``; the friction bound is the last one's."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for label, (pattern, report) in stages.items():
        d = report.dynamics
        moment = np.where(pattern.in_flight, np.nan, np.linalg.norm(d.moment[:, :2], axis=1))
        ax[0].plot(pattern.t, moment, lw=1, label=label)
        ax[1].plot(pattern.t, np.linalg.norm(d.force[:, :2], axis=1), lw=1, label=f"|F_xy| {label}")
    label, (pattern, report) = list(stages.items())[-1]
    bound = mu * np.where(pattern.in_flight, 0.0, np.maximum(report.dynamics.force[:, 2], 0.0))
    of = f", {label}" if len(stages) > 1 else ""
    ax[1].plot(pattern.t, bound, "k--", lw=1, label=f"friction bound μ F_z (μ = {mu:g}{of})")
    return _time_plot(plt, fig, ax, shade, ("|moment error| [N·m]", "horizontal force [N]"), "moment_force",
                      "Moment error about the desired ZMP, and horizontal force against friction")


def zmp_top_plot(robot, pattern, report) -> Plot:
    """Desired ZMP (and, when compensated, the input's ``zmp0``) and detailed-model ZMP over the soles [m]."""
    plt = pyplot()
    soles = []  # each contact phase's sole rectangle at its touchdown, (4, 2) [m]
    for side in ("left", "right"):
        corners = sole_corners_world(robot, pattern, side)[:, :, :2]
        touchdowns = np.flatnonzero(np.diff(np.concatenate([[0], pattern.foot(side).contact.astype(int)])) == 1)
        soles += [corners[k] for k in touchdowns]
    xy = pattern.zmp[:, :2]
    span = np.ptp(np.concatenate([xy, *soles]), axis=0) + 0.02
    fig, ax = plt.subplots(figsize=(12, float(np.clip(10 * span[1] / span[0] + 1.5, 2.5, 9.0))))
    for rectangle in soles:
        ax.fill(*rectangle.T, color="0.9", ec="0.5", lw=0.5)
    if "zmp0_x" in pattern.columns:
        ax.plot(*pattern.stack("zmp0_x", "zmp0_y").T, lw=1, label="desired ZMP (input)")
        ax.plot(*xy.T, lw=1, label="desired ZMP (compensated)")
    else:
        ax.plot(*xy.T, lw=1, label="desired ZMP")
    real = np.where(report.considered[:, None], report.real_zmp, np.nan)
    ax.plot(*real.T, lw=0.8, ls=":", label="detailed-model ZMP")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    title = "ZMP over the soles in contact (from above)"
    ax.set_title(title)
    return render(plt, fig, "zmp_top", title, tight=True)


def _contact_soles(robot, pattern) -> list[tuple[str, np.ndarray]]:
    """Each contact phase's sole corners [m] (4, 3) at its touchdown, with its side."""
    soles = []
    for side in ("left", "right"):
        corners = sole_corners_world(robot, pattern, side)
        touchdowns = np.flatnonzero(np.diff(np.concatenate([[0], pattern.foot(side).contact.astype(int)])) == 1)
        soles += [(side, corners[k]) for k in touchdowns]
    return soles


def off_the_floor(robot, pattern) -> bool:
    """Whether a sole corner in contact is more than :data:`FLOOR_TOLERANCE` off z = 0."""
    return any(np.max(np.abs(c[:, 2])) > FLOOR_TOLERANCE for _, c in _contact_soles(robot, pattern))


def stair_profile_plot(robot, pattern) -> Plot:
    """Sole heights [m] in contact against x [m] (each phase's sole from the side, swing paths, the desired ZMP's
    height), and each sole frame's height [m] over time."""
    plt = pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(10, 7))
    colors = {"left": "tab:blue", "right": "tab:orange"}
    labelled = set()
    for side, corners in _contact_soles(robot, pattern):
        order = np.argsort(corners[:, 0])
        label = None if side in labelled else f"{side} sole in contact"
        labelled.add(side)
        ax[0].plot(corners[order, 0], corners[order, 2], color=colors[side], lw=3, solid_capstyle="butt", label=label)
    for side in ("left", "right"):
        foot = pattern.foot(side)
        swing = np.where(foot.contact, np.nan, foot.position[:, 2])
        ax[0].plot(foot.position[:, 0], swing, color=colors[side], lw=0.6, ls=":", label=f"{side} sole frame, swing")
        ax[1].plot(pattern.t, foot.position[:, 2], color=colors[side], lw=1, label=f"{side} sole frame")
    ax[0].plot(pattern.zmp[:, 0], pattern.zmp[:, 2], "k", lw=0.8, label="desired ZMP height")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("z [m]")
    ax[0].grid(alpha=0.3)
    ax[0].legend(loc="upper left", fontsize=8)
    title = "Stair profile: soles in contact from the side, and their heights over time"
    return _time_plot(plt, fig, ax[1:], pattern, ("sole height z [m]",), "stair_profile", title)


def report_plots(pattern, report, robot) -> list[Plot]:
    """The plots of one pattern's :class:`~gaitfix.reporting.metrics.Report`: error, moment and force, ZMP."""
    label = Path(pattern.source).name
    series = {label: (pattern, report)}
    return [
        zmp_error_plot(series, pattern, f"Equivalent ZMP error of the detailed model ({label})"),
        moment_force_plot(series, pattern, robot.config.friction),
        zmp_top_plot(robot, pattern, report),
        joint_effort_plot(pattern, report, robot),
        *([stair_profile_plot(robot, pattern)] if off_the_floor(robot, pattern) else []),
    ]


def compensation_plots(result, robot) -> list[Plot]:
    """The four plots of a :class:`~gaitfix.compensation.stages.Compensation` (five off the floor)."""
    final = result.final
    stages = {name: (stage.pattern, stage.report) for name, stage in result.stages.items()}
    return [
        zmp_error_plot(stages, final.pattern, "Equivalent ZMP error of the detailed model, per stage"),
        models_plot(final.pattern, final.modification),
        moment_force_plot(stages, final.pattern, robot.config.friction),
        zmp_top_plot(robot, final.pattern, final.report),
        *([stair_profile_plot(robot, final.pattern)] if off_the_floor(robot, final.pattern) else []),
    ]


def write_plots(plots: list[Plot], folder) -> list[Path]:
    """Write each plot as ``<folder>/<name>.png`` (the folder created if needed); returns the paths."""
    folder = Path(folder)
    written = []
    for plot in plots:
        path = plot_path(folder, plot.name)
        with atomic_write(path, "wb") as stream:
            stream.write(plot.png)
        written.append(path)
    return written


def plot_compensation(result, robot, folder) -> list[Path]:
    """Write the :func:`compensation_plots` PNGs into ``folder``."""
    return write_plots(compensation_plots(result, robot), folder)


EFFORT_LABELLED = 8
"""At most this many joints (the highest peaks) are named in the legend of :func:`joint_effort_plot`."""


def joint_effort_plot(pattern, report, robot) -> Plot:
    """Each joint's ``|τ| / effort`` over time (the report's ``effort_ratio``), the limit 1 dashed; the
    :data:`EFFORT_LABELLED` joints of the highest peaks named, the others thin and grey."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 1, figsize=(10, 5))
    names, ratio = JointLimits(robot).effort_joints(), report.effort_ratio
    peaks = np.max(ratio, axis=0, initial=0.0) if len(ratio) else np.zeros(len(names))
    named = set(np.argsort(-peaks, kind="stable")[:EFFORT_LABELLED].tolist())
    for j, name in enumerate(names):
        if j in named:
            ax.plot(pattern.t, ratio[:, j], lw=1, label=f"{name} (peak {peaks[j]:.2f})")
        else:
            ax.plot(pattern.t, ratio[:, j], lw=0.5, color="0.6")
    ax.axhline(1.0, color="k", ls="--", lw=1, label="URDF effort")
    title = "Joint torques of the detailed model against the URDF effort limits"
    return _time_plot(plt, fig, [ax], pattern, ("|τ| / effort",), "joint_effort", title)
