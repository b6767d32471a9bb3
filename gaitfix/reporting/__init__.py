"""Reports: the metrics of a pattern on a robot, and their human table."""

from gaitfix.reporting.metrics import Report, report

__all__ = ["Report", "report"]
