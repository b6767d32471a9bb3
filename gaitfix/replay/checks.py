"""``gaitfix replay --fail-on`` checks and the summary printed on stdout.

Checks (several may be given, repeated or comma-separated):

- ``fall``: the robot fell.
- ``slip`` or ``slip:MM``: a contact phase slipped more than MM millimetres
  (default :data:`DEFAULT_SLIP_MM`).
- ``zmp:MM``: the RMS distance between measured CoP and desired ZMP
  (``zmp_tracking.rms_mm``, touchdowns excluded) exceeds MM millimetres.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from gaitfix.errors import InputError

DEFAULT_SLIP_MM = 5.0
"""[mm] Threshold of ``--fail-on slip`` without a value."""
KINDS = ("fall", "slip", "zmp")


@dataclass(frozen=True)
class Check:
    """One ``--fail-on`` check: ``kind`` in :data:`KINDS`, ``limit_mm`` for slip and zmp."""

    kind: str
    limit_mm: float | None = None

    def failure(self, summary: dict) -> str | None:
        """Why ``summary`` fails this check, or None when it passes."""
        if self.kind == "fall":
            return f"the robot fell at t={summary['t_fall_s']:.3f} s" if summary["fell"] else None
        if self.kind == "slip":
            value = summary["slip"]["max_mm"]
            return f"slip {value:.2f} mm exceeds {self.limit_mm:g} mm" if value > self.limit_mm else None
        value = summary["zmp_tracking"]["rms_mm"]
        return f"ZMP tracking RMS {value:.2f} mm exceeds {self.limit_mm:g} mm" if value > self.limit_mm else None


def parse_checks(values: Iterable[str]) -> list[Check]:
    """``--fail-on`` values (``fall``, ``slip[:MM]``, ``zmp:MM``, comma-separated) to checks.

    Raises:
        InputError: An unknown check or a missing/bad number.
    """
    checks = []
    for value in values:
        for item in filter(None, (part.strip() for part in value.split(","))):
            kind, _, number = item.partition(":")
            if kind not in KINDS:
                raise InputError(f"--fail-on {item!r}: unknown check; valid: fall, slip[:MM], zmp:MM")
            if kind == "fall":
                if number:
                    raise InputError(f"--fail-on {item!r}: fall takes no value")
                checks.append(Check("fall"))
                continue
            if not number and kind == "slip":
                checks.append(Check("slip", DEFAULT_SLIP_MM))
                continue
            try:
                limit = float(number)
            except ValueError:
                raise InputError(f"--fail-on {item!r}: expected {kind}:MM with MM a number of millimetres") from None
            if not limit >= 0:
                raise InputError(f"--fail-on {item!r}: MM must be a non-negative number of millimetres")
            checks.append(Check(kind, limit))
    return checks


def failures(summary: dict, checks: Iterable[Check]) -> list[str]:
    """The reasons of every failed check."""
    return [reason for check in checks if (reason := check.failure(summary)) is not None]


def format_summary(summary: dict) -> str:
    """A few aligned lines summarising a replay's JSON object."""
    tr, td, slip = summary["zmp_tracking"], summary["zmp_tracking"]["touchdown"], summary["slip"]
    fall = f"yes, at t={summary['t_fall_s']:.3f} s" if summary["fell"] else "no"
    rows = [
        ("pattern", f"{summary['pattern']}  ({summary['samples']} samples, {summary['duration_s']:.3f} s)"),
        ("robot", summary["robot"]),
        ("fell", fall),
        ("ZMP tracking", f"median {tr['median_mm']:.1f} mm, RMS {tr['rms_mm']:.1f} mm, max {tr['max_mm']:.1f} mm "
                         f"({tr['samples']} samples; measured CoP vs desired ZMP)"),
        ("touchdowns", f"median {td['median_mm']:.1f} mm, RMS {td['rms_mm']:.1f} mm, max {td['max_mm']:.1f} mm "
                       f"({td['samples']} samples)"),
    ]
    if "model_zmp_tracking" in summary:
        mt = summary["model_zmp_tracking"]
        rows.append(("vs detailed model", f"median {mt['median_mm']:.1f} mm, RMS {mt['rms_mm']:.1f} mm, "
                                          f"max {mt['max_mm']:.1f} mm"))
    rows += [
        ("slip", f"max {slip['max_mm']:.2f} mm per contact phase, total {slip['total_mm']:.2f} mm "
                 f"({slip.get('phases', 0)} phases)"),
        ("placement", f"soles in contact off the pattern's by max {summary['placement']['max_mm']:.1f} mm, "
                      f"RMS {summary['placement']['rms_mm']:.1f} mm"),
        ("speed", f"{summary['realtime_factor']:.1f}x real time"),
    ]
    if "stabilizer" in summary:
        st = summary["stabilizer"]
        rows.append(("stabilizer", f"ankle offsets max {st['max_offset_mrad']:.1f} mrad, "
                                   f"RMS {st['rms_offset_mrad']:.1f} mrad"))
    torque = summary.get("torque", {})
    if torque.get("over_limit"):
        rows.append(("torque", f"{len(torque['over_limit'])} joints peaked above their URDF effort limit "
                               f"(worst {torque['joint']}, {torque['max_ratio']:.2f}x; not enforced)"))
    elif torque.get("joint") is not None:
        enforced = "clipped at the URDF efforts" if summary["settings"].get("effort_limits") else "not enforced"
        rows.append(("torque", f"worst servo |τ|/effort {torque['max_ratio']:.2f} ({torque['joint']} at "
                               f"t={torque['t_max_s']:.3f} s; {enforced})"))
    if torque.get("median_difference_joint") is not None:
        rows.append(("", f"servo vs pattern torque: median |difference| at most {torque['median_difference_ratio']:.3f}"
                         f" of the effort ({torque['median_difference_joint']})"))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
