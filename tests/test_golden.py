"""Conformance-style golden files: each tests/golden/<case>/case.toml names an input, a robot,
`gaitfix compensate` arguments and the expected output, compared column by column as `gaitfix diff`
does: t exactly, every other column within the case's atol."""

import tomllib
from pathlib import Path

import pytest
from click.testing import CliRunner

from gaitfix.cli import cli
from gaitfix.io import read_pattern
from gaitfix.pattern.diff import compare_patterns

GOLDEN = Path(__file__).parent / "golden"
CASES = sorted(p.parent.name for p in GOLDEN.glob("*/case.toml"))


def run_case(name: str, output: Path) -> dict:
    folder = GOLDEN / name
    case = tomllib.loads((folder / "case.toml").read_text())
    args = ["compensate", str(folder / case["input"]), "--robot", str(folder / case["robot"]), "-o", str(output)]
    result = CliRunner().invoke(cli, args + case["args"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return case


@pytest.mark.parametrize("name", CASES)
def test_output_matches_the_golden_file(name, tmp_path):
    output = tmp_path / "out.csv"
    case = run_case(name, output)
    got, expected = read_pattern(output), read_pattern(GOLDEN / name / case["expected"])
    assert list(got.columns) == list(expected.columns)
    others = [column for column in expected.columns if column != "t"]
    for columns, atol in ((["t"], 0.0), (others, case["atol"])):
        diff = compare_patterns(got, expected, atol=atol, columns=columns)
        assert diff.equal, f"{diff.count} values beyond atol {atol:g}: first {diff.first}, worst {diff.worst}"


def test_there_is_a_golden_case():
    assert CASES
