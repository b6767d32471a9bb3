"""gaitfix: dynamics error compensation for humanoid gait patterns.

Takenaka, Matsumoto, Yoshiike, "Real Time Motion Generation and Control for
Biped Robot -- 3rd Report: Dynamics Error Compensation", IROS 2009, applied
offline to any humanoid URDF.

The public API is imported lazily so that ``import gaitfix`` (and the
command line's ``--help``) stays fast; Pinocchio is only loaded when a robot
is::

    import gaitfix
    pattern = gaitfix.read_pattern("walk.csv")
    robot = gaitfix.load_robot("robot.toml")
    result = gaitfix.report(pattern, robot)
    compensated = gaitfix.compensate(pattern, robot)   # knee, FF-3 + FB
    ff2 = gaitfix.compensate(pattern, robot, gaitfix.Options(ff="ff2", knee=False))
"""

from importlib import import_module

__version__ = "0.1.0"

_LAZY = {
    "GaitPattern": "gaitfix.pattern.gait_pattern",
    "load_pattern": "gaitfix.kinematics.com_input",
    "write_pattern": "gaitfix.io",
    "load_robot": "gaitfix.model",
    "Robot": "gaitfix.model",
    "evaluate": "gaitfix.dynamics.centroidal",
    "report": "gaitfix.reporting",
    "Report": "gaitfix.reporting",
    "stream_report": "gaitfix.reporting.stream",
    "generate_walk": "gaitfix.generate.walk",
    "compensate": "gaitfix.compensation.pipeline",
    "Options": "gaitfix.compensation.options",
    "identify": "gaitfix.compensation.identify",
}

__all__ = ["__version__", "read_pattern", *_LAZY]


def read_pattern(path, robot=None):
    """Read a pattern file: :func:`gaitfix.io.read_pattern`, or with ``robot``
    :func:`gaitfix.kinematics.com_input.load_pattern` (a file giving the CoM converted to the root)."""
    if robot is None:
        return import_module("gaitfix.io").read_pattern(path)
    return import_module("gaitfix.kinematics.com_input").load_pattern(path, robot)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'gaitfix' has no attribute {name!r}")
