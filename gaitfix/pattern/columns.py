"""The columns of a gait pattern: their names, which are required, which are points, tilts, headings.

The vocabulary of the file contract (docs/gait-pattern.md): SI units (s, m, rad, N), world frame x
forward, y left, z up; a foot's pose is ``<lfoot|rfoot>_<x|y|z|roll|pitch|yaw>``.
"""

from __future__ import annotations

from gaitfix.errors import PatternError

POSE_SUFFIXES = ("x", "y", "z", "roll", "pitch", "yaw")
FOOT_PREFIX = {"left": "lfoot", "right": "rfoot"}

REQUIRED_COLUMNS: tuple[str, ...] = (
    ("t", "zmp_x", "zmp_y")
    + tuple(f"body_{s}" for s in POSE_SUFFIXES)
    + tuple(f"lfoot_{s}" for s in POSE_SUFFIXES)
    + tuple(f"rfoot_{s}" for s in POSE_SUFFIXES)
    + ("lfoot_contact", "rfoot_contact")
)
"""Columns every pattern has."""

BODY_POSITION_COLUMNS = ("body_x", "body_y", "body_z")
"""The root link's position [m]; a file may give the CoM instead (:data:`COM_COLUMNS`)."""
COM_COLUMNS = ("com_x", "com_y", "com_z")
"""The CoM [m], which a file may give in place of :data:`BODY_POSITION_COLUMNS` (cart-table
planners plan it); only a robot turns it into the root position (:mod:`gaitfix.kinematics.com_input`),
so a :class:`~gaitfix.pattern.gait_pattern.GaitPattern` never holds it."""

OPTIONAL_COLUMNS: tuple[str, ...] = (
    "zmp_z",
    "fz",
    "zmp0_x",
    "zmp0_y",
    "mdfd_mx",
    "mdfd_my",
    "mdfd_fx",
    "mdfd_fy",
    "pend_x",
    "pend_y",
    "wheel_pitch",
    "wheel_roll",
)
"""Named optional columns; ``q_<joint>`` and ``x_<anything>`` are accepted too."""

OPTIONAL_PREFIXES = ("q_", "x_")
CONTACT_COLUMNS = ("lfoot_contact", "rfoot_contact")
POINT_COLUMNS: tuple[str, ...] = (
    "zmp_x",
    "zmp_y",
    "zmp_z",
    "zmp0_x",
    "zmp0_y",
    *(f"{p}_{a}" for p in ("body", "lfoot", "rfoot") for a in "xyz"),
)
"""Columns of points [m], checked for values that look like millimetres against the soles' middle."""
VECTOR_COLUMNS = ("pend_x", "pend_y")
"""Columns of displacements [m], checked for values that look like millimetres."""
TILT_COLUMNS: tuple[str, ...] = tuple(f"{p}_{a}" for p in ("body", "lfoot", "rfoot") for a in ("roll", "pitch"))
"""Columns of tilts [rad], checked for values that look like degrees."""
YAW_COLUMNS: tuple[str, ...] = tuple(f"{p}_yaw" for p in ("lfoot", "rfoot", "body"))
"""Columns of headings [rad], checked for turning rates that look like degrees (the soles first: a swing
turns them faster than the body)."""


def is_known_column(name: str) -> bool:
    """Whether ``name`` is a column the contract allows."""
    return (
        name in REQUIRED_COLUMNS
        or name in OPTIONAL_COLUMNS
        or any(name.startswith(p) and len(name) > len(p) for p in OPTIONAL_PREFIXES)
    )


def gives_com(names, source: str = "<pattern>") -> bool:
    """Whether the column ``names`` give the CoM (``com_x, com_y, com_z``) in place of the root position.

    Raises:
        PatternError: ``com_*`` together with ``body_x``, ``body_y`` or ``body_z``, or only some of
            ``com_x, com_y, com_z``; names the columns.
    """
    com = [c for c in COM_COLUMNS if c in names]
    if not com:
        return False
    body = [c for c in BODY_POSITION_COLUMNS if c in names]
    if body:
        raise PatternError(f"both {', '.join(com)} (the CoM) and {', '.join(body)} (the root link) are given; "
                           "keep one of the two", source, column=com[0])
    missing = [c for c in COM_COLUMNS if c not in names]
    if missing:
        raise PatternError(f"{', '.join(com)} without {', '.join(missing)}; give all of com_x, com_y, com_z "
                           "or body_x, body_y, body_z", source, column=missing[0])
    return True
