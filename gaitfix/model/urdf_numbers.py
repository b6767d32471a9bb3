"""A URDF's numbers: decimal, finite, three to a vector, or one ConfigError naming them.

urdfdom reads numbers its own way and, when it cannot, drops the element
they are in (a link's inertial, a visual) and goes on. Here a number is
what :data:`NUMBER` matches (ASCII digits, an optional sign, fraction and
exponent: no ``nan``, ``inf``, ``2,8``, ``1_0`` or ``0x10``) and finite as
a float (not ``1e999``); a vector is three of them separated by white
space. A fault names the file, the link or joint, the element, the
attribute and its value, e.g.
``robot.urdf: link 'l_thigh': <mass value="2,8">: not a number``.
"""

from __future__ import annotations

import functools
import math
import re
import xml.etree.ElementTree as ET

from gaitfix.errors import ConfigError

NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
"""A number in a URDF (ASCII digits only: Python's float would take "١٢")."""
_VECTOR = re.compile(r"\s*{0}\s+{0}\s+{0}\s*".format(NUMBER.pattern))


@functools.lru_cache(maxsize=4096)
def _scalar(text: str) -> float | None:
    """A finite decimal number (white space around it allowed), or None (cached: URDFs repeat "0")."""
    if not NUMBER.fullmatch(text.strip()):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


@functools.lru_cache(maxsize=4096)
def _vector(text: str) -> tuple[float, float, float] | None:
    """Three finite decimal numbers separated by white space, or None (URDFs repeat "0 0 0": cached)."""
    if not _VECTOR.fullmatch(text):
        return None
    values = tuple(float(part) for part in text.split())
    return values if all(math.isfinite(v) for v in values) else None


class UrdfFaults:
    """The values of one URDF file's attributes, or its faults as ConfigErrors (source: the file ``source``).

    ``owner`` names the link or joint (``"link 'l_thigh'"``), ``element`` the XML element
    (``"inertial><origin"`` for ``<inertial><origin …>``), ``key`` the attribute.
    """

    def __init__(self, source: str):
        self.source = source

    def error(self, owner: str, message: str) -> ConfigError:
        """The fault ``message`` of ``owner`` ("" for the whole robot)."""
        return ConfigError(f"{owner}: {message}" if owner else message, self.source)

    def number(self, owner: str, element: str, key: str, text: str | None) -> float:
        """The attribute ``key`` of ``element`` as a finite float (``text`` None: missing)."""
        if text is None:
            raise self.error(owner, f"<{element}> has no {key} attribute")
        value = _scalar(text)
        if value is not None:
            return value
        if not NUMBER.fullmatch(text.strip()):
            raise self.error(owner, f'<{element} {key}="{text}">: not a number')
        raise self.error(owner, f'<{element} {key}="{text}">: not finite')

    def vector(self, owner: str, element: str, key: str, text: str | None, default: str | None) -> tuple[float, ...]:
        """The attribute ``key`` of ``element`` as three finite floats (missing: ``default``; None: required)."""
        text = default if text is None else text
        if text is None:
            raise self.error(owner, f"<{element}> has no {key} attribute")
        values = _vector(text)
        if values is not None:
            return values
        parts = text.split()
        if len(parts) != 3:
            raise self.error(owner, f'<{element} {key}="{text}">: {len(parts)} numbers, not 3')
        for part in parts:
            if not NUMBER.fullmatch(part):
                raise self.error(owner, f'<{element} {key}="{text}">: {part!r} is not a number')
        raise self.error(owner, f'<{element} {key}="{text}">: not finite')

    def origin(self, owner: str, element: ET.Element | None, tag: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``xyz`` [m] and ``rpy`` [rad] of an ``<origin>`` (None or missing: zeros); ``tag`` names it."""
        if element is None:
            return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        return (self.vector(owner, tag, "xyz", element.get("xyz"), "0 0 0"),
                self.vector(owner, tag, "rpy", element.get("rpy"), "0 0 0"))
