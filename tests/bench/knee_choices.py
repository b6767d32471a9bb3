"""The knee stage's choices on every input of issue 14 (item 3): a table, one row per input.

    .venv/bin/python tests/bench/knee_choices.py [--json FILE] [--only NAME]

Per input: the ZMP error max / RMS [mm] of the input and of the telescopic knee stage alone (the
pipeline's ``knee`` stage), the pipeline's output ZMP shift max / RMS [mm] with the telescopic knee
stage (``--pattern-model telescopic``) and without it (``--knee off``), ``auto``'s choice (the knee
stage kept when its error is not above the input's, :func:`~gaitfix.compensation.knee.choice.keeps_telescopic`)
and whether it keeps the default's max shift ≤ ``--knee off``'s, with the runs' times [s].
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from robots import BIPED130, PATTERNS, knee_inputs  # noqa: E402
from test_other_robots import example_robot_data_dir  # noqa: E402


def measure(name: str, path: Path, config: Path) -> dict:
    """One input's row (module docstring)."""
    from gaitfix import load_robot
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.errors import DivergenceError
    from gaitfix.kinematics.com_input import load_pattern

    robot = load_robot(config)
    pattern = load_pattern(path, robot)

    def run(**options):
        start = time.perf_counter()
        try:
            summary = compensate(pattern, robot, **options).summary()
        except DivergenceError as error:
            summary = {**error.summary, "diverged": True}
        summary["seconds"] = time.perf_counter() - start
        return summary

    def pair(entry: dict) -> list[float]:
        return [entry["max_mm"], entry["rms_mm"]]

    knee, off = run(knee="telescopic"), run(knee=False)
    errors = [pair(knee["stages"][stage]["zmp_error"]) for stage in ("input", "knee")]
    diverged = {"telescopic": "diverged" in knee, "knee_off": "diverged" in off}
    shifts = {key: None if diverged[key] else pair(summary["output"]["zmp_shift"])
              for key, summary in (("telescopic", knee), ("knee_off", off))}
    by_error = errors[1][0] <= errors[0][0] and errors[1][1] <= errors[0][1]
    both = by_error and None not in shifts.values() and shifts['telescopic'][0] <= shifts['knee_off'][0]
    if diverged["telescopic"] and diverged["knee_off"]:
        choice = "(both diverged)"
    elif diverged["telescopic"] or diverged["knee_off"]:
        choice = "none" if diverged["telescopic"] else "telescopic"
    else:
        choice = "telescopic" if by_error else "none"
    chosen = shifts["telescopic" if choice == "telescopic" else "knee_off"] if "both" not in choice else None
    return {"input": name, "file": str(path), "input_mm": errors[0], "knee_only_mm": errors[1],
            "shift_mm": shifts, "diverged": diverged, "knee_error_not_above_input": by_error, "choice": choice, "choice_error_and_shift": both,
            "default_shift_mm": chosen,
            "default_max_shift_not_above_knee_off": None if chosen is None or shifts["knee_off"] is None
            else chosen[0] <= shifts["knee_off"][0],
            "seconds": {"telescopic": knee["seconds"], "knee_off": off["seconds"]}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the rows as JSON here")
    parser.add_argument("--only", default="", help="only the inputs whose name contains this")
    args = parser.parse_args()
    rows = []
    fmt = "{:.1f} / {:.1f}".format
    with tempfile.TemporaryDirectory() as folder:
        inputs = knee_inputs(Path(folder), example_robot_data_dir())
        inputs["biped130 run_6kmh (sample run)"] = (PATTERNS / "biped130_run_6kmh.csv", BIPED130)
        for name, (path, config) in inputs.items():
            if args.only not in name:
                continue
            row = measure(name, path, config)
            rows.append(row)
            s = {key: "diverged" if value is None else fmt(*value) for key, value in row["shift_mm"].items()}
            print(f"| {name} | {fmt(*row['input_mm'])} | {fmt(*row['knee_only_mm'])} | {s['telescopic']} | "
                  f"{s['knee_off']} | {row['choice']} | {row['default_max_shift_not_above_knee_off']} | {row['choice_error_and_shift']} | "
                  f"{row['seconds']['telescopic']:.2f} / {row['seconds']['knee_off']:.2f} |", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
