"""PNG plots of a compensation, like the paper's figures (matplotlib, Agg backend, no display).

- ``zmp_error.png``: equivalent ZMP error over time per stage (Takenaka 2009, Fig. 14).
- ``models.png``: pendulum displacement and flywheel inclination per plane (Fig. 15).
- ``moment_force.png``: residual moment and declared horizontal force with the friction bounds (Fig. 16).
- ``zmp_top.png``: desired (input and modified) and detailed-model ZMP over the soles, from above.

Double support and flight phases are shaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitfix.io.atomic import atomic_write


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade_phases(ax, pattern) -> None:
    """Shade double support (grey) and flight (blue) on a time axis."""
    t = pattern.t
    left, right = pattern.foot("left").contact, pattern.foot("right").contact
    for mask, color, label in ((left & right, "0.85", "double support"), (~left & ~right, "#cfe3ff", "flight")):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
        for i, (start, stop) in enumerate(zip(edges[::2], edges[1::2])):
            ax.axvspan(t[start], t[stop - 1], color=color, lw=0, zorder=0, label=label if i == 0 else None)


def _save(fig, path: Path) -> None:
    with atomic_write(path, "wb") as stream:
        fig.savefig(stream, format="png", dpi=110)


def _finish(plt, fig, ax, pattern, ylabels, title: str, path: Path, legend_all: bool = True) -> Path:
    """Label, shade and grid the time axes ``ax``, then write the figure to ``path``."""
    for i, (axis, label) in enumerate(zip(ax, ylabels)):
        _shade_phases(axis, pattern)
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
        if legend_all or i == 0:
            axis.legend(loc="upper right", fontsize=8)
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    _save(fig, path)
    plt.close(fig)
    return path


def plot_compensation(result, robot, folder) -> list[Path]:
    """Write the four PNGs of a :class:`~gaitfix.compensation.pipeline.Compensation` into ``folder``."""
    plt = _pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    final = result.final
    pattern = final.pattern
    t = pattern.t
    written = []

    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for name, stage in result.stages.items():
        error = np.nan_to_num(stage.report.dynamics.zmp_error) * 1e3
        for axis, column in zip(ax, error.T):
            axis.plot(stage.pattern.t, column, lw=1, label=name)
    written.append(_finish(plt, fig, ax, pattern, ("ZMP error x (forward) [mm]", "ZMP error y (left) [mm]"),
                           "Equivalent ZMP error of the detailed model, per stage", folder / "zmp_error.png",
                           legend_all=False))

    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    motion = final.modification
    for j, plane in enumerate(("sagittal", "lateral")):
        ax[0].plot(t, motion.pendulum[:, j] * 1e3, lw=1, label=plane)
        ax[1].plot(t, motion.flywheel[:, j] * 1e3, lw=1, label=plane)
    written.append(_finish(plt, fig, ax, pattern, ("pendulum x_p [mm]", "flywheel θ_w [mrad]"),
                           "Compensation model states (total over stages)", folder / "models.png"))

    fig, ax = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for name, stage in result.stages.items():
        d = stage.report.dynamics
        residual = np.nan_to_num(d.zmp_error) * d.force[:, 2:3]
        ax[0].plot(stage.pattern.t, np.linalg.norm(residual, axis=1), lw=1, label=name)
    d = final.report.dynamics
    mu = robot.config.friction
    ax[1].plot(t, np.linalg.norm(d.force[:, :2], axis=1), lw=1, label="|F_xy| (detailed model, output)")
    ax[1].plot(t, mu * np.maximum(d.force[:, 2], 0.0), "k--", lw=1, label="μ F_z")
    written.append(_finish(plt, fig, ax, pattern, ("|moment error| [N·m]", "horizontal force [N]"),
                           "Moment error about the desired ZMP, and horizontal force against friction",
                           folder / "moment_force.png"))

    fig, ax = plt.subplots(figsize=(12, 4))
    from gaitfix.robot.support import sole_corners_world

    for side in ("left", "right"):
        corners = sole_corners_world(robot, pattern, side)[:, :, :2]
        contact = pattern.foot(side).contact
        starts = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int)])) == 1)
        for k in starts:
            ax.fill(*corners[k].T, color="0.9", ec="0.5", lw=0.5)
    zmp0 = pattern.stack("zmp0_x", "zmp0_y") if "zmp0_x" in pattern.columns else pattern.zmp[:, :2]
    ax.plot(*zmp0.T, lw=1, label="desired ZMP (input)")
    ax.plot(*pattern.zmp[:, :2].T, lw=1, label="desired ZMP (output)")
    ax.plot(*final.report.real_zmp.T, lw=0.8, ls=":", label="detailed-model ZMP (output)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("ZMP over the soles (from above)")
    written.append(folder / "zmp_top.png")
    _save(fig, written[-1])
    plt.close(fig)
    return written
