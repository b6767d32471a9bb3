"""``gaitfix convert``: CSV <-> MCAP."""

from __future__ import annotations

import click


@click.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
def convert(source, target):
    """Convert a pattern between CSV and MCAP (by extension), losslessly."""
    from gaitfix.io import read_pattern, write_pattern

    write_pattern(read_pattern(source), target)
