"""Reports: the ZMP error and limits of a pattern on a robot (each compensation stage's too), their
table, plots and HTML page."""

from gaitfix.reporting.metrics import Report, report

__all__ = ["Report", "report"]
