"""The visual writer's CPU time inside ``gaitfix compensate``'s windowed run, and its ``/robot/joint_effort`` part.

Usage: ``python tests/bench/writer_time.py PATTERN`` (biped130; e.g. ``samples/patterns/biped130_walk_4kmh.csv``
or ``out/bench/biped130_walk_4kmh_x10.csv``, made by ``tests/bench/bench.py``). Runs
:func:`~gaitfix.compensation.windows.compensate_windows` once without and once with the visual channels, the
rows written as ``gaitfix compensate`` writes them; prints per run the whole CPU time [s], the writer's (its
``write`` calls and its closing) and :class:`~gaitfix.visuals.joint_effort.EffortChannel`'s (also per
sample [µs]), and the file's size [MB].
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from gaitfix.compensation.windows import compensate_windows
from gaitfix.kinematics.com_input import load_pattern
from gaitfix.model import load_robot
from gaitfix.visuals.channels import open_visual_writer

BIPED130 = Path(__file__).resolve().parents[2] / "samples" / "robots" / "biped130" / "biped130.toml"


class Timed:
    """An object whose ``add`` and ``close`` are timed (CPU [s] in ``spent``)."""

    def __init__(self, inner):
        self.inner, self.spent = inner, 0.0

    def add(self, *args) -> None:
        start = time.process_time()
        self.inner.add(*args)
        self.spent += time.process_time() - start

    def close(self) -> None:
        start = time.process_time()
        self.inner.close()
        self.spent += time.process_time() - start


def run(pattern, robot, path: Path, visuals: bool) -> dict:
    """One windowed compensation written to ``path``: CPU of the whole, of the writer, of its effort channel."""
    start, writing, effort = time.process_time(), 0.0, None
    with open_visual_writer(path, robot, visuals=visuals) as writer:
        if getattr(writer, "_effort", None) is not None:
            writer._effort = effort = Timed(writer._effort)

        def write(rows, dynamics) -> None:
            nonlocal writing
            begin = time.process_time()
            writer.write(rows, dynamics)
            writing += time.process_time() - begin

        compensate_windows(pattern, robot, write)
        closing = time.process_time()
    writing += time.process_time() - closing
    spent = 0.0 if effort is None else effort.spent
    return {"cpu_s": time.process_time() - start, "writer_s": writing, "joint_effort_s": spent,
            "joint_effort_us_per_sample": spent / len(pattern) * 1e6, "size_mb": path.stat().st_size / 2**20}


def main() -> None:
    robot = load_robot(BIPED130)
    pattern = load_pattern(sys.argv[1], robot)
    with tempfile.TemporaryDirectory() as folder:
        for visuals in (False, True):
            record = run(pattern, robot, Path(folder) / "out.mcap", visuals)
            print(f"{sys.argv[1]} ({len(pattern)} samples) visuals={visuals}:",
                  {key: round(value, 2) for key, value in record.items()})


if __name__ == "__main__":
    main()
