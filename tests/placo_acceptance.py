"""Issue 14, item 1's acceptance measure on the PlaCo walks of ``tests/data/placo`` (their README).

For each pattern ``gaitfix compensate`` runs with default options; on its output:

- **excess ZMP move** [m] per sample: how far the desired ZMP moved, ``|p − p₀|`` (xy; ``p₀`` the
  input's, ``zmp0_*``), minus how far ``p₀`` lies outside the support polygon of the soles in
  contact (0 inside; :func:`gaitfix.dynamics.support.support_polygons` and ``margins``, as the report
  measures its margins). A ZMP that must come back into the polygon moves at least that far; the
  issue asks for at most 50 mm more, at every sample;
- the output's ``gaitfix report``: max ZMP error (≤ 1 mm), friction violations, desired and
  detailed-model ZMP outside the polygon (none);
- the rest the pipeline padded the input with (``padded_s``; more than 3 s means the pipeline ran
  again with the longer rest), the wall and CPU time of ``gaitfix compensate`` (a subprocess: with
  its start-up) and the CPU time of ``compensate()`` alone (:func:`pipeline_cpu_s`).

``python tests/placo_acceptance.py`` (gaitfix's venv) prints the table, running the real CLI in a
subprocess for the wall time; ``tests/test_placo_patterns.py`` asserts the limits.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TESTS = Path(__file__).resolve().parent
DATA = TESTS / "data" / "placo"
BIPED130_CONFIG = TESTS.parent / "samples" / "robots" / "biped130" / "biped130.toml"

MAX_EXCESS_MOVE = 0.050  # [m]
MAX_ZMP_ERROR_MM = 1.0
FIRST_REST_S = 3.0  # [s] the first rest the pipeline tries (rest.REST_TRIES)


def pattern_files() -> list[Path]:
    return sorted(DATA.glob("*.csv"))


def robot_of(path: Path) -> str:
    """``biped130``, ``talos`` or ``g1`` from the file name ``<robot>_<walk>_<variant>.csv``."""
    return path.stem.split("_")[0]


def write_configs(folder: Path) -> dict[str, Path]:
    """Robot name → config TOML: biped130's sample, Talos and G1 as tests/test_other_robots.py writes them.

    Needs example-robot-data (raises LookupError without it).
    """
    sys.path.insert(0, str(TESTS))
    from test_other_robots import example_robot_data_dir, g1_toml, talos_toml

    robots = example_robot_data_dir()
    if robots is None:
        raise LookupError("example-robot-data is not installed: no Talos/G1 URDFs")
    configs = {"biped130": BIPED130_CONFIG}
    for name, make in (("talos", talos_toml), ("g1", g1_toml)):
        configs[name] = folder / f"{name}.toml"
        configs[name].write_text(make(robots))
    return configs


def zmp_moves(output, robot) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a compensated pattern: how far the desired ZMP moved, ``|p − p₀|``, and how far
    ``p₀`` lies outside the support polygon, ``max(0, −margin(p₀))`` (NaN in flight), each (N,) [m].

    Their difference is the excess move of the module docstring.
    """
    from gaitfix.dynamics.support import support_polygons
    from gaitfix.geometry.polygons import margins
    input_zmp = output.stack("zmp0_x", "zmp0_y")
    moved = np.linalg.norm(output.zmp[:, :2] - input_zmp, axis=1)
    (margin,) = margins(support_polygons(robot, output), input_zmp)
    return moved, np.maximum(0.0, -margin)


@dataclass
class Measure:
    """One pattern's numbers (module docstring)."""

    pattern: str
    max_excess_mm: float
    t_max_excess_s: float
    max_moved_mm: float
    max_outside_mm: float  # how far the input ZMP lies outside the polygon, at most
    zmp_error_max_mm: float
    friction_violations: int
    desired_outside: int
    real_outside: int
    padded_s: float
    wall_s: float | None = None
    cpu_s: float | None = None  # user + system time of the `gaitfix compensate` process [s]
    pipeline_cpu_s: float | None = None  # CPU time of compensate() in this process, best of 3 [s]
    diverged: str | None = None  # gaitfix's message when compensate exited 3 (the numbers are then NaN)

    @property
    def needed_more_rest(self) -> bool:
        return self.padded_s > FIRST_REST_S

    def failures(self) -> list[str]:
        """The issue's limits this pattern misses, in words (empty: it passes)."""
        if self.diverged:
            return [f"compensate diverged (exit 3): {self.diverged}"]
        out = []
        if not self.max_excess_mm <= MAX_EXCESS_MOVE * 1e3:
            out.append(f"ZMP moved {self.max_excess_mm:.1f} mm more than needed at t = {self.t_max_excess_s:.3f} s "
                       f"(at most {MAX_EXCESS_MOVE * 1e3:g})")
        if not self.zmp_error_max_mm <= MAX_ZMP_ERROR_MM:
            out.append(f"max ZMP error {self.zmp_error_max_mm:.2f} mm (at most {MAX_ZMP_ERROR_MM:g})")
        for name in ("friction_violations", "desired_outside", "real_outside"):
            if getattr(self, name):
                out.append(f"{name} = {getattr(self, name)}")
        return out


def measure(input_path: Path, output_path: Path, compensate_report: dict, robot,
            wall_s: float | None = None, cpu_s: float | None = None) -> Measure:
    """The numbers of one compensated pattern: ``output_path`` as written by ``gaitfix compensate``."""
    import gaitfix

    output = gaitfix.read_pattern(output_path, robot)
    moved, outside = zmp_moves(output, robot)
    excess = moved - outside
    k = int(np.nanargmax(excess))
    summary = gaitfix.report(output, robot).summary  # what `gaitfix report` says of the output
    return Measure(
        pattern=input_path.stem,
        max_excess_mm=float(excess[k]) * 1e3,
        t_max_excess_s=float(output.t[k]),
        max_moved_mm=float(np.max(moved)) * 1e3,
        max_outside_mm=float(np.nanmax(outside)) * 1e3,
        zmp_error_max_mm=summary["zmp_error"]["max_mm"],
        friction_violations=summary["friction"]["violations"],
        desired_outside=summary["support"]["desired_outside"],
        real_outside=summary["support"]["real_outside"],
        padded_s=float(compensate_report["padded_s"]),
        wall_s=wall_s,
        cpu_s=cpu_s,
    )


def diverged(input_path: Path, message: str, wall_s: float | None = None, cpu_s: float | None = None) -> Measure:
    """The measure of a pattern whose compensation diverged (exit 3): NaN numbers, the message kept."""
    nan = float("nan")
    return Measure(input_path.stem, nan, nan, nan, nan, nan, 0, 0, 0, nan, wall_s=wall_s, cpu_s=cpu_s,
                   diverged=message.strip() or "exit 3")


def run_cli(input_path: Path, config: Path, robot, folder: Path) -> Measure:
    """``gaitfix compensate`` (default options) in a subprocess, timed, and the measure of its output."""
    output, report = folder / f"{input_path.stem}.out.csv", folder / f"{input_path.stem}.report.json"
    gaitfix = Path(sys.executable).with_name("gaitfix")
    start, before = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    run = subprocess.run([str(gaitfix), "compensate", str(input_path), "--robot", str(config), "-o", str(output),
                          "--report", str(report)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if run.returncode == 3:
        return diverged(input_path, run.stderr, wall, cpu)
    if run.returncode != 0:
        raise RuntimeError(f"gaitfix compensate {input_path.name}: exit {run.returncode}: {run.stderr}")
    return measure(input_path, output, json.loads(report.read_text()), robot, wall, cpu)


def pipeline_cpu_s(path: Path, robot, runs: int = 3) -> float:
    """CPU time [s] of ``compensate()`` (default options) on ``path`` in this process, the best of ``runs``
    after a first run (imports, model identification): robust to other processes sharing the cores."""
    import gaitfix
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.errors import DivergenceError

    pattern = gaitfix.read_pattern(path, robot)
    times = []
    for _ in range(runs + 1):
        start = time.process_time()
        try:
            compensate(pattern, robot)
        except DivergenceError:
            pass
        times.append(time.process_time() - start)
    return min(times[1:])


def table(measures: list[Measure]) -> str:
    head = ("| pattern | excess move max [mm] | at t [s] | moved max [mm] | input outside max [mm] | "
            "max ZMP error [mm] | friction viol. | desired outside | detailed outside | rest [s] | >3 s rest | "
            "compensate wall / CPU [s] | compensate() CPU [s] | pass |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for m in measures:
        lines.append(f"| {m.pattern} | {m.max_excess_mm:.1f} | {m.t_max_excess_s:.3f} | {m.max_moved_mm:.1f} | "
                     f"{m.max_outside_mm:.1f} | {m.zmp_error_max_mm:.3f} | {m.friction_violations} | "
                     f"{m.desired_outside} | {m.real_outside} | {m.padded_s:g} | {'yes' if m.needed_more_rest else 'no'} | "
                     f"{m.wall_s:.2f} / {m.cpu_s:.2f} | {m.pipeline_cpu_s:.3f} | {'yes' if not m.failures() else 'NO'} |")
        if m.diverged:
            lines[-1] = (f"| {m.pattern} | diverged (exit 3) after {m.wall_s:.2f} s ({m.cpu_s:.2f} s CPU; compensate() "
                         f"{m.pipeline_cpu_s:.3f} s): {m.diverged} |")
    return "\n".join(lines)


def main() -> int:
    import gaitfix

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        configs = write_configs(folder)
        robots = {name: gaitfix.load_robot(path) for name, path in configs.items()}
        measures = []
        for path in pattern_files():
            name = robot_of(path)
            measures.append(run_cli(path, configs[name], robots[name], folder))
            measures[-1].pipeline_cpu_s = pipeline_cpu_s(path, robots[name])
            print(f"{path.stem}: {measures[-1].failures() or 'passes'}", file=sys.stderr, flush=True)
    print(table(measures))
    return 0 if all(not m.failures() for m in measures) else 1


if __name__ == "__main__":
    sys.exit(main())
