"""Shared fixtures: a small valid pattern, broken variants of it, raw file writers."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st
from mcap.writer import Writer

from gaitfix.pattern import columns as pattern_columns
from gaitfix.pattern import contract
from gaitfix.pattern.columns import REQUIRED_COLUMNS
from gaitfix.pattern.gait_pattern import GaitPattern

pytest_plugins = ["robots"]
"""The robot fixtures (``biped130``, ``standing_pattern``, ...) live in tests/robots.py."""

N_SAMPLES = 50
RATE_HZ = 200.0
FOOT_Y = 0.08  # [m]


def standing_columns(n: int = N_SAMPLES, t0: float = 0.0) -> dict[str, np.ndarray]:
    """Standing still at 200 Hz: body 0.8 m up, feet at y = +-0.08 m, both in contact."""
    cols = {name: np.zeros(n) for name in REQUIRED_COLUMNS}
    cols["t"] = t0 + np.arange(n) / RATE_HZ
    cols["body_z"] = np.full(n, 0.8)
    cols["lfoot_y"] = np.full(n, FOOT_Y)
    cols["rfoot_y"] = np.full(n, -FOOT_Y)
    cols["lfoot_contact"] = np.ones(n)
    cols["rfoot_contact"] = np.ones(n)
    return cols


@pytest.fixture
def columns() -> dict[str, np.ndarray]:
    """Writable columns of the standing pattern."""
    return standing_columns()


@pytest.fixture
def pattern() -> GaitPattern:
    """A valid standing pattern: 50 samples at 200 Hz, feet at +-0.08 m, contact 1."""
    return GaitPattern.from_columns(standing_columns(), source="standing")


def _set(name: str, row: int, value: float):
    def apply(cols):
        cols[name] = cols[name].copy()
        cols[name][row - 1] = value
    return apply


def _drop(name: str):
    return lambda cols: cols.pop(name)


def _add(name: str):
    return lambda cols: cols.__setitem__(name, np.zeros(N_SAMPLES))


def _shift_time(row: int, by: float):
    def apply(cols):
        cols["t"] = cols["t"].copy()
        cols["t"][row - 1:] += by
    return apply


# name: (mutation of the standing columns, expected row, expected column, words in the message)
BAD_CASES = {
    "missing column": (_drop("body_yaw"), None, None, "missing column(s) body_yaw"),
    "unknown column": (_add("knee_angle"), None, None, "unknown column 'knee_angle'"),
    "nan": (_set("zmp_x", 11, float("nan")), 11, "zmp_x", "not a finite number"),
    "inf": (_set("body_z", 4, float("inf")), 4, "body_z", "not a finite number"),
    "non-increasing time": (_set("t", 21, 0.095), 21, "t", "does not increase"),
    "non-uniform time": (_shift_time(31, 0.001), 31, "t", "non-uniform time step"),
    "contact 0.5": (_set("lfoot_contact", 6, 0.5), 6, "lfoot_contact", "must be 0 or 1"),
    "contact 2": (_set("rfoot_contact", 8, 2.0), 8, "rfoot_contact", "must be 0 or 1"),
    "millimetres": (_set("body_x", 13, 1500.0), 13, "body_x", "millimetres"),
    "feet 12 m apart": (_set("rfoot_y", 5, -12.0), 5, "rfoot_y", "from the left sole along y"),
    "degrees": (_set("lfoot_pitch", 7, 5.0), 7, "lfoot_pitch", "is this file in degrees?"),
    "foot 5 mm up": (_set("lfoot_z", 9, 0.005), 9, "lfoot_z", "5.0 mm off the ground"),
}


@pytest.fixture(params=sorted(BAD_CASES))
def bad_case(request):
    """(columns breaking one rule, expected 1-based row, column, message words)."""
    mutate, row, column, words = BAD_CASES[request.param]
    cols = standing_columns()
    mutate(cols)
    return cols, row, column, words


def assert_names(error: Exception, source: str, row: int | None, column: str | None, words: str):
    """The error's one line names the file, the row and column, and what is wrong."""
    text = str(error)
    assert text.startswith(source), text
    assert words in text, text
    if row is not None:
        assert re.search(rf"\brow {row}\b", text), text
        assert error.row == row
    if column is not None:
        assert f"column {column}" in text, text
        assert error.column == column


@pytest.fixture
def write_raw_csv():
    """Write columns (any values) as CSV without any checks."""
    def write(path: Path, cols: dict[str, np.ndarray]) -> Path:
        with open(path, "w", newline="") as stream:
            writer = csv.writer(stream, lineterminator="\n")
            writer.writerow(cols)
            writer.writerows(zip(*([repr(float(v)) for v in c] for c in cols.values())))
        return path
    return write


@pytest.fixture
def write_raw_mcap():
    """Write one JSON message per dict (or raw bytes) on a channel (default /gait/pattern)."""
    def write(path: Path, samples: list[dict | bytes], topic: str = "/gait/pattern") -> Path:
        with open(path, "wb") as stream:
            writer = Writer(stream)
            writer.start()
            schema = writer.register_schema("raw", "jsonschema", b"{}")
            channel = writer.register_channel(topic, "json", schema)
            for i, sample in enumerate(samples):
                data = sample if isinstance(sample, bytes) else json.dumps(sample).encode()
                writer.add_message(channel, i * 5_000_000, data, i * 5_000_000)
            writer.finish()
        return path
    return write


def rows_of(cols: dict[str, np.ndarray]) -> list[dict]:
    """Columns to one dict per sample (floats as-is)."""
    names = list(cols)
    return [dict(zip(names, map(float, values))) for values in zip(*cols.values())]


@pytest.fixture(scope="session")
def patterns():
    """Hypothesis strategy ``patterns(min_t=...)`` drawing valid patterns.

    Random finite floats, subnormal and huge ones included, within the
    contract (points within 5 m of each other about a random horizontal origin
    up to 10 000 km away, rolls and pitches within 90°, headings turning
    within contract.MAX_YAW_RATE give or take whole turns, feet in contact within
    1 mm of a ground height of their own and tilted within 0.35 rad (on a slope within contract.MAX_SLOPE)),
    random q_ (within 4π) and x_ columns, time uniform from a random start.
    """
    return random_patterns


_POSITION = st.floats(-2.5, 2.5, allow_nan=False)  # about the origin: every span within contract.MAX_SPAN
_ORIGIN = st.floats(-1e7, 1e7, allow_nan=False)
_TILT = st.floats(-0.5 * np.pi, 0.5 * np.pi)
_ANY = st.floats(allow_nan=False, allow_infinity=False)
_JOINT_ANGLE = st.floats(-contract.MAX_JOINT_ANGLE, contract.MAX_JOINT_ANGLE)


@st.composite
def _headings(draw, n: int, dt: float) -> dict[str, np.ndarray]:
    """The yaw columns: one heading from any start within contract.MAX_YAW / 2, turning at most
    contract.MAX_YAW_RATE between samples, each column within 0.7 rad of it (the soles and the body within
    90° of each other), give or take whole turns (a heading wrapped into [-π, π) or not)."""
    start = draw(st.floats(-0.5 * contract.MAX_YAW, 0.5 * contract.MAX_YAW))
    most = 0.99 * contract.MAX_YAW_RATE * dt
    turns = draw(st.lists(st.floats(-most, most), min_size=n - 1, max_size=n - 1))
    heading = start + np.concatenate([[0.0], np.cumsum(turns)])
    columns = {}
    for name in pattern_columns.YAW_COLUMNS:
        wraps = draw(st.lists(st.integers(-1, 1), min_size=n - 1, max_size=n - 1))
        columns[name] = heading + draw(st.floats(-0.7, 0.7)) + 2 * np.pi * np.concatenate([[0], np.cumsum(wraps)])
    return columns
_SOLE = st.floats(-0.001, 0.001, allow_nan=False)  # a sole in contact: at most 2 mm from where it touched down
_SOLE_TILT = st.floats(-0.35, 0.35)  # on a slope within contract.MAX_SLOPE
_EXTRA = st.lists(
    st.tuples(st.sampled_from(["q_", "x_"]),
              st.text(st.characters(blacklist_categories=("Cs", "Zs", "Cc")) | st.sampled_from(",\"' "),
                      min_size=1, max_size=8).filter(lambda s: s == s.strip())),
    max_size=4, unique_by=lambda p: p[0] + p[1])


@st.composite
def random_patterns(draw, min_t: float = -100.0) -> GaitPattern:
    n = draw(st.integers(2, 12))
    t0 = draw(st.floats(min_t, 100.0, allow_nan=False))
    dt = draw(st.floats(1e-3, 0.1))
    cols = {"t": t0 + dt * np.arange(n)}
    origin = {"x": draw(_ORIGIN), "y": draw(_ORIGIN), "z": 0.0}
    headings = draw(_headings(n, dt))
    for name in REQUIRED_COLUMNS[1:]:
        if name.endswith("_contact"):
            cols[name] = np.array(draw(st.lists(st.sampled_from([0.0, 1.0]), min_size=n, max_size=n)))
        elif name.endswith(("_x", "_y", "_z")):
            cols[name] = origin[name[-1]] + np.array(draw(st.lists(_POSITION, min_size=n, max_size=n)))
        elif name.endswith(("_roll", "_pitch")):
            cols[name] = np.array(draw(st.lists(_TILT, min_size=n, max_size=n)))
        elif name.endswith("_yaw"):
            cols[name] = headings[name]
        else:
            cols[name] = np.array(draw(st.lists(_ANY, min_size=n, max_size=n)))
    for foot in ("lfoot", "rfoot"):
        soles = draw(_POSITION) + np.array(draw(st.lists(_SOLE, min_size=n, max_size=n)))
        contact = cols[f"{foot}_contact"] == 1.0
        cols[f"{foot}_z"] = np.where(contact, soles, cols[f"{foot}_z"])
        for angle in ("roll", "pitch"):
            tilts = np.array(draw(st.lists(_SOLE_TILT, min_size=n, max_size=n)))
            cols[f"{foot}_{angle}"] = np.where(contact, tilts, cols[f"{foot}_{angle}"])
    if draw(st.booleans()):
        cols["fz"] = np.array(draw(st.lists(_ANY, min_size=n, max_size=n)))
    for prefix, rest in draw(_EXTRA):
        values = _JOINT_ANGLE if prefix == "q_" else _ANY
        cols[prefix + rest] = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    return GaitPattern.from_columns(cols, source="<hypothesis>")


def assert_identical(a: GaitPattern, b: GaitPattern) -> None:
    """Same column names in the same order, same float64 bits."""
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        assert a.columns[name].tobytes() == b.columns[name].tobytes(), name


def traced_peak(call):
    """``call()``'s result and the peak of the memory traced by tracemalloc [bytes] while it ran."""
    import tracemalloc

    tracemalloc.start()
    try:
        return call(), tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
