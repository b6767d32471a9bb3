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

from gaitfix.io.atomic import atomic_write
from gaitfix.robot.config import SIDES
from gaitfix.robot.dynamics import GRAVITY


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade_double_support(ax, pattern) -> None:
    both = pattern.foot("left").contact & pattern.foot("right").contact
    edges = np.flatnonzero(np.diff(np.concatenate([[0], both.astype(int), [0]])))
    for i, (start, stop) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(pattern.t[start], pattern.t[stop - 1], color="0.88", lw=0, zorder=0,
                   label="double support" if i == 0 else None)


def _mark_fall(ax, replay) -> None:
    if replay.fell:
        ax.axvline(replay.t_fall, color="red", lw=1.5, ls="--", label=f"fall ({replay.t_fall:.3f} s)")


def _save(fig, path: Path) -> None:
    with atomic_write(path, "wb") as stream:
        fig.savefig(stream, format="png", dpi=110)


def plot_replay(replay, pattern, robot, folder, model_zmp: np.ndarray | None = None) -> list[Path]:
    """Write the replay PNGs into ``folder`` (created if needed); returns their paths."""
    plt = _pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    t = pattern.t
    written = []

    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x (forward)", "y (left)"))):
        _shade_double_support(ax, pattern)
        ax.plot(t, pattern.zmp[:, i] * 1e3, color="k", lw=1.2, label="desired ZMP")
        if model_zmp is not None:
            ax.plot(t, model_zmp[:, i] * 1e3, color="tab:orange", lw=1, ls="--", label="detailed-model ZMP")
        ax.plot(t, replay.zmp[:, i] * 1e3, color="tab:blue", lw=1, label="measured CoP (MuJoCo)")
        _mark_fall(ax, replay)
        ax.set_ylabel(f"ZMP {name} [mm]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=8)
    axes[0].set_title(f"Replay of {Path(pattern.source).name} on {robot.name}")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    path = folder / "replay_zmp.png"
    _save(fig, path)
    plt.close(fig)
    written.append(path)

    fig, axes = plt.subplots(2, 1, figsize=(11, 5.5), sharex=True)
    weight = robot.mass * GRAVITY
    _shade_double_support(axes[0], pattern)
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
    path = folder / "replay_contact.png"
    _save(fig, path)
    plt.close(fig)
    written.append(path)
    return written
