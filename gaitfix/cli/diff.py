"""``gaitfix diff``: compare two pattern files column by column (CI golden files)."""

from __future__ import annotations

import click

from gaitfix.cli.types import FiniteFloat

ATOL = 1e-9
"""Default absolute tolerance [column units]: far below any physical meaning, above float noise."""


def _split_columns(ctx, param, values: tuple[str, ...]) -> list[str] | None:
    """``--columns a,b --columns c`` -> ``["a", "b", "c"]``; None when not given."""
    names = [name.strip() for value in values for name in value.split(",") if name.strip()]
    if values and not names:
        raise click.BadParameter("give at least one column name", ctx, param)
    return names or None


@click.command()
@click.argument("first", metavar="A", type=click.Path(dir_okay=False))
@click.argument("second", metavar="B", type=click.Path(dir_okay=False))
@click.option("--atol", type=FiniteFloat(), default=ATOL, show_default=True, metavar="ABS",
              help="Absolute tolerance, in each column's units [s, m, rad, N, N·m].")
@click.option("--rtol", type=FiniteFloat(), default=0.0, show_default=True, metavar="REL",
              help="Relative tolerance, a fraction of |b| (the value in B).")
@click.option("--columns", multiple=True, metavar="NAMES", callback=_split_columns,
              help="Compare only these columns (comma-separated or repeated); default all, t included.")
def diff(first, second, atol, rtol, columns):
    """Compare the patterns A and B (CSV or MCAP, any combination) column by column.

    A value a of A differs from b of B when |a - b| > atol + rtol * |b|
    (numpy.isclose's convention, B being the reference). Prints the first
    and the worst (largest |a - b|) difference with time, column and values.
    Exit 0 when equal within tolerance, 1 when they differ, 2 when a file is
    unreadable or the patterns cannot be compared (different columns, named
    per side, or numbers of samples).
    """
    from gaitfix.errors import CheckFailed
    from gaitfix.io import read_pattern
    from gaitfix.pattern.diff import compare_patterns

    result = compare_patterns(read_pattern(first), read_pattern(second), atol=atol, rtol=rtol, columns=columns)
    click.echo(f"{first} vs {second}: {len(result.columns)} column(s) x {result.samples} samples, "
               f"differ when |a - b| > {atol:g} + {rtol:g} |b|")
    if result.equal:
        click.echo(f"equal within tolerance; largest |a - b|: {_describe(result.largest)}")
        return
    click.echo(f"first: {_describe(result.first)}")
    click.echo(f"worst: {_describe(result.worst)}")
    raise CheckFailed(f"{first} and {second} differ: {result.count} values beyond tolerance in "
                      f"{len(result.differing)} column(s): {', '.join(result.differing)}")


def _describe(difference) -> str:
    """``column zmp_x at t=1.25 s (row 251): a=0.1, b=0.2, |a - b| = 0.1``."""
    return (f"column {difference.column} at t={difference.t!r} s (row {difference.row}): "
            f"a={difference.a!r}, b={difference.b!r}, |a - b| = {difference.abs:.6g}")
