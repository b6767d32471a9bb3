"""Click parameter types of gaitfix's options.

:class:`FiniteFloat` is the type of every float option: click's ``float``
takes ``nan``, ``inf`` and ``1e999`` (an infinity), which no option means (a
``--fail-above nan`` gate never fails, ``--speed inf`` is no walk). A value
that is not a finite number is a usage error (exit 2, one line naming the
command and the option), raised while the command's options are parsed,
before any work. Ranges are checked where the values are used (the API's
functions), so that they hold for every caller.
"""

from __future__ import annotations

import math

import click


class FiniteFloat(click.ParamType):
    """A finite float.

    Args:
        unit: Unit for the message (``"s"``, ``"km/h"``), or ``""``.
    """

    name = "float"

    def __init__(self, unit: str = ""):
        self.unit = unit

    def convert(self, value, param, ctx) -> float:
        try:
            number = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number.", param, ctx)
        if not math.isfinite(number):
            unit = f" [{self.unit}]" if self.unit else ""
            self.fail(f"{value!r} is not a finite number; give a finite number{unit}.", param, ctx)
        return number

    def __repr__(self) -> str:
        return f"FiniteFloat({self.unit!r})"
