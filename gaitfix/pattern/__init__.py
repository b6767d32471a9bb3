"""The gait pattern: its columns, its contract (docs/gait-pattern.md) and the comparison of two.

The bottom of the data path: everything else reads or writes a :class:`GaitPattern`.
"""

from gaitfix.pattern.gait_pattern import GaitPattern

__all__ = ["GaitPattern"]
