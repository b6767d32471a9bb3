"""Click parameter types of gaitfix's options.

:class:`FiniteFloat` is the type of every float option: click's ``float``
takes ``nan``, ``inf`` and ``1e999`` (an infinity), which no option means (a
``--fail-above nan`` gate never fails, ``--speed inf`` is no walk). A value
that is not a finite number is one :class:`~gaitfix.errors.InputError` (exit 2,
one line naming the option), raised while the command's options are parsed,
before any work. Ranges are checked where the values are used (the API's
functions), so that they hold for every caller.
"""

from __future__ import annotations

import math

import click

from gaitfix.errors import InputError


class FiniteFloat(click.ParamType):
    """A finite float.

    Args:
        unit: Unit for the message (``"s"``, ``"km/h"``), or ``""``.
    """

    name = "float"

    def __init__(self, unit: str = ""):
        self.unit = unit

    def convert(self, value, param, ctx) -> float:
        if isinstance(param, click.Option) and param.opts:
            name = max(param.opts, key=len)
        else:
            name = param.human_readable_name if param is not None else "value"
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise InputError(f"{name}: {value!r} is not a number") from None
        if not math.isfinite(number):
            unit = f" [{self.unit}]" if self.unit else ""
            raise InputError(f"{name}: {value!r} is not a finite number; give a finite number{unit}")
        return number

    def __repr__(self) -> str:
        return f"FiniteFloat({self.unit!r})"
