"""``gaitfix convert``: CSV <-> MCAP."""

from __future__ import annotations

import click


@click.command()
@click.argument("source", type=click.Path(dir_okay=False))
@click.argument("target", type=click.Path(dir_okay=False))
def convert(source, target):
    """Convert a pattern between CSV and MCAP (by extension), losslessly.

    Every column keeps its float64 bits, both ways. MCAP -> MCAP keeps the
    gaitfix metadata record (robot, options; version becomes this gaitfix's);
    CSV has no place for it, so MCAP -> CSV drops it, with a note on stderr.
    Exit 2 on an unknown extension (checked before reading) or unreadable input.
    """
    from gaitfix.io import pattern_format, read_metadata, read_pattern, write_pattern
    from gaitfix.io.outputs import Use, check_outputs

    source_format, target_format = pattern_format(source), pattern_format(target)
    check_outputs([Use("SOURCE", source)], [Use("TARGET", target)])
    pattern = read_pattern(source)
    metadata = read_metadata(source) if source_format == ".mcap" else {}
    if target_format == ".csv":
        dropped = [key for key in metadata if key != "version"]
        if dropped:
            click.echo(f"note: {target}: CSV cannot hold the MCAP metadata ({', '.join(dropped)}); "
                       "not kept", err=True)
        metadata = {}
    write_pattern(pattern, target, metadata=metadata)
