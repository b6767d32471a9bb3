"""What the Foxglove channels cost ``gaitfix compensate``: time, peak memory and file size, with and without.

Usage: ``python tests/bench/visuals_overhead.py PATTERN [--runs R]`` (e.g. ``out/bench/biped130_hour_at_rest.csv``,
made by ``python tests/bench/bench.py --hour``). Each run is a fresh process running ``gaitfix compensate PATTERN
--robot biped130 -o OUT.mcap`` (and ``--no-visuals``), the two alternating; prints per variant the median wall and
CPU time [s], the peak resident memory [MB] and the output's size [MB], and the ratios.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BIPED130 = ROOT / "samples" / "robots" / "biped130" / "biped130.toml"
ONE = """
import json, resource, sys, time
from gaitfix.cli import cli
wall, cpu = time.perf_counter(), time.process_time()
cli.main(sys.argv[1:], standalone_mode=False)
print(json.dumps({"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run(pattern: str, out: Path, visuals: bool) -> dict:
    args = [sys.executable, "-c", ONE, "compensate", pattern, "--robot", str(BIPED130), "-o", str(out)]
    done = subprocess.run(args + ([] if visuals else ["--no-visuals"]), check=True, capture_output=True, text=True)
    record = json.loads(done.stdout.strip().splitlines()[-1])
    record["size_mb"] = out.stat().st_size / 2**20
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("pattern")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    records = {True: [], False: []}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(args.runs):
            for visuals in (True, False):
                records[visuals].append(run(args.pattern, Path(folder) / "out.mcap", visuals))
    medians = {v: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for v, rs in records.items()}
    for visuals, name in ((True, "visuals"), (False, "no visuals")):
        print(name, {k: round(v, 2) for k, v in medians[visuals].items()})
    print("ratio", {k: round(medians[True][k] / medians[False][k], 3) for k in medians[True]})


if __name__ == "__main__":
    main()
