"""PNG plots of a replay (matplotlib, Agg backend, no display).

- ``replay_zmp.png``: measured centre of pressure, desired ZMP and (when
  known) the detailed model's ZMP over time, x and y [mm]; double support
  shaded, the fall marked.
- ``replay_contact.png``: vertical force per foot relative to m g, and the
  body's tilt [rad] against the fall threshold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitfix.dynamics.centroidal import GRAVITY
from gaitfix.model.config import SIDES
from gaitfix.reporting.plots import pyplot, render, shade_phases, write_plots

REPLAY_PLOTS = ("replay_zmp", "replay_contact")
"""The names of the plots :func:`plot_replay` writes (NAME.png), in order."""


def _mark_fall(ax, replay) -> None:
    if replay.fell:
        ax.axvline(replay.t_fall, color="red", lw=1.5, ls="--", label=f"fall ({replay.t_fall:.3f} s)")


def plot_replay(replay, pattern, robot, folder, model_zmp: np.ndarray | None = None) -> list[Path]:
    """Write the replay PNGs into ``folder`` (created if needed); returns their paths."""
    plt = pyplot()
    t = pattern.t
    title = f"Replay of {Path(pattern.source).name} on {robot.name}"

    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x (forward)", "y (left)"))):
        shade_phases(ax, pattern)
        ax.plot(t, pattern.zmp[:, i] * 1e3, color="k", lw=1.2, label="desired ZMP")
        if model_zmp is not None:
            ax.plot(t, model_zmp[:, i] * 1e3, color="tab:orange", lw=1, ls="--", label="detailed-model ZMP")
        ax.plot(t, replay.zmp[:, i] * 1e3, color="tab:blue", lw=1, label="measured CoP (MuJoCo)")
        _mark_fall(ax, replay)
        ax.set_ylabel(f"ZMP {name} [mm]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    zmp = render(plt, fig, "replay_zmp", title)

    fig, axes = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True)
    weight = robot.mass * GRAVITY
    shade_phases(axes[0], pattern)
    for side in SIDES:
        axes[0].plot(t, replay.foot_force[side] / weight, lw=1, label=f"{side} foot")
    axes[0].set_ylabel("F_z / m g")
    axes[0].legend(loc="upper left", fontsize=8)
    axes[1].plot(t, replay.tilt, lw=1, color="tab:purple", label="body tilt")
    axes[1].axhline(replay.settings.fall_tilt, color="red", lw=1, ls=":", label="fall threshold")
    axes[1].set_ylabel("tilt [rad]")
    axes[1].set_xlabel("t [s]")
    axes[1].legend(loc="upper left", fontsize=8)
    for ax in axes:
        _mark_fall(ax, replay)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    contact = render(plt, fig, "replay_contact", f"Contact forces and tilt, {title[0].lower()}{title[1:]}")
    return write_plots([zmp, contact], folder)
