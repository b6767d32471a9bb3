"""How PlaCo's HumanoidParameters shape its desired ZMP, and what gaitfix does with it (a measuring tool).

Two halves, in two venvs (placo pins ``pin==3.8.0``, which must not enter gaitfix's ``.venv``):

- ``generate`` (PlaCo's venv, ``tests/placo/.venv/bin/python``): the patterns of
  :mod:`make_placo_patterns` with some of :func:`make_placo_patterns.parameters_of`'s values overridden,
  into ``OUT/<tag>/``, e.g.
  ``generate /tmp/sweep --only g1_straight_com g1_turning_com --set single_support_timesteps=20``;
- ``measure`` (gaitfix's venv): for every ``OUT/*/*.csv``, how far the input ZMP lies outside the soles'
  hull at most, and issue 14 item 1's acceptance numbers (tests/placo_acceptance.py: excess move, max
  ZMP error, violations) of ``compensate()`` with optional CLI-like options and ``[compensation]``
  overrides, e.g. ``measure /tmp/sweep --ff ff2`` or ``measure /tmp/sweep --gain pendulum_damping=1.2``.

Writes nothing in the repository (OUT should be outside it, e.g. /tmp).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def generate(argv) -> int:
    parser = argparse.ArgumentParser(prog="sweep_placo_parameters.py generate")
    parser.add_argument("out", type=Path)
    parser.add_argument("--only", nargs="+", required=True)
    parser.add_argument("--set", nargs="*", default=[], help="PARAM=VALUE overrides of HumanoidParameters")
    parser.add_argument("--tag", help="sub-folder name (default from the overrides)")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    import make_placo_patterns as mpp

    overrides = dict((k, _value(v)) for k, v in (s.split("=", 1) for s in args.set))
    tag = args.tag or ("_".join(f"{k}={v}" for k, v in overrides.items()) or "committed")
    original = mpp.parameters_of

    def parameters_of(spec):
        p = original(spec)
        for key, value in overrides.items():
            setattr(p, key, value)
        return p

    mpp.parameters_of = parameters_of
    return mpp.main([str(args.out / tag), "--only", *args.only, "--build", str(args.out / "build")])


def measure(argv) -> int:
    parser = argparse.ArgumentParser(prog="sweep_placo_parameters.py measure")
    parser.add_argument("out", type=Path, help="folder of tag folders, or of CSVs")
    parser.add_argument("--ff", default=None)
    parser.add_argument("--fb", choices=("on", "off"), default=None)
    parser.add_argument("--knee", choices=("on", "off"), default=None)
    parser.add_argument("--refine", action="store_true")
    parser.add_argument("--gain", nargs="*", default=[], help="[compensation] KEY=VALUE overrides")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE.parent))
    import tempfile
    import tomllib

    import numpy as np
    import placo_acceptance as pa

    import gaitfix
    from gaitfix.compensation.pipeline import compensate
    from gaitfix.errors import DivergenceError

    files = sorted(args.out.glob("*/*.csv")) or sorted(args.out.glob("*.csv"))
    options = {"ff": args.ff} if args.ff else {}
    options.update({k: v == "on" for k, v in (("fb", args.fb), ("knee", args.knee)) if v is not None})
    if args.refine:
        options["refine"] = True
    gains = dict((k, _value(v)) for k, v in (s.split("=", 1) for s in args.gain))
    print(f"options {options or 'default'}, gains {gains or 'default'}")
    print("| case | pattern | input outside max [mm] | excess max [mm] | at t [s] | moved max [mm] | "
          "max ZMP error [mm] | friction viol. | desired outside | detailed outside |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        configs = pa.write_configs(Path(tmp))
        for path in files:
            config = configs[pa.robot_of(path)]
            if gains:
                if config.parent != Path(tmp):  # biped130's sample config: its URDF path is relative to it
                    raise SystemExit(f"--gain: only the configs written to a temporary folder, not {config}")
                text = config.read_text()
                if "compensation" in tomllib.loads(text):
                    raise SystemExit(f"{config} has a [compensation] table already: --gain appends one")
                config = Path(tmp) / f"{path.parent.name}_{path.stem}.toml"
                config.write_text(text + "\n[compensation]\n" + "".join(f"{k} = {v!r}\n" for k, v in gains.items()))
            robot = gaitfix.load_robot(config)
            pattern = gaitfix.read_pattern(path, robot)
            try:
                result = compensate(pattern, robot, **options)
            except DivergenceError as error:
                print(f"| {path.parent.name} | {path.stem} | | diverged: {error} |")
                continue
            output = result.pattern
            moved, outside = pa.zmp_moves(output, robot)
            excess = moved - outside
            k = int(np.nanargmax(excess))
            summary = gaitfix.report(output, robot).summary
            print(f"| {path.parent.name} | {path.stem} | {np.nanmax(outside) * 1e3:.1f} | {excess[k] * 1e3:.1f} | "
                  f"{output.t[k]:.3f} | {np.nanmax(moved) * 1e3:.1f} | {summary['zmp_error']['max_mm']:.3f} | "
                  f"{summary['friction']['violations']} | {summary['support']['desired_outside']} | "
                  f"{summary['support']['real_outside']} |", flush=True)
    return 0


if __name__ == "__main__":
    command, rest = sys.argv[1], sys.argv[2:]
    sys.exit({"generate": generate, "measure": measure}[command](rest))
