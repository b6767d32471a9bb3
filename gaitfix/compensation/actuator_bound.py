"""The compensation's bound on the actuators: it must not ask the motors for more than its input did.

From the stages' reports (``joint_limits``, :mod:`~gaitfix.reporting.joint_limits`: the detailed
model's joint torques and velocities against the URDF's limits, every sample), the output keeps

    worst |τ| / effort  ≤  max(1, the input's worst |τ| / effort)
    velocity violations ≤  the input's velocity violations

A compensation that breaks either is refused (``gaitfix compensate`` exits 1) with the joint, the time
and the ratio, and the first stage that broke it: the compensation moves the body (pendulum,
flywheel) to keep friction and the support polygon, and that motion is what the legs must drive.
The pipeline does not yet trade either limit against the other (no bound on the models'
accelerations in the loop): where the bound binds, the output is written but the command fails.
"""

from __future__ import annotations

from gaitfix.errors import CheckFailed


def actuator_regressions(summary: dict) -> list[str]:
    """What the output of a compensation JSON (:meth:`~gaitfix.compensation.stages.Compensation.summary`)
    asks beyond the bound (module docstring), one sentence per broken bound; empty when it keeps them."""
    stages = summary["stages"]
    names = list(stages)
    given, output = stages[names[0]]["joint_limits"], summary["output"]["joint_limits"]
    allowed = max(1.0, given["worst_effort_ratio"])
    problems = []
    if output["worst_effort_ratio"] > allowed:
        first = next(name for name in names if stages[name]["joint_limits"]["worst_effort_ratio"] > allowed)
        problems.append(
            f"{output['worst_effort_joint']} at t={output['t_worst_effort_s']:.3f} s needs "
            f"{output['worst_effort_ratio']:.3f} × its URDF effort, above {allowed:.3f} (max of 1 and the "
            f"input's {given['worst_effort_ratio']:.3f}, {given['worst_effort_joint']}); first above it: stage {first}")
    if output["velocity_violations"] > given["velocity_violations"]:
        first = next(name for name in names
                     if stages[name]["joint_limits"]["velocity_violations"] > given["velocity_violations"])
        worst = next((w for w in output["worst"] if w["kind"] == "velocity"), None)
        where = "" if worst is None else (f"; worst {worst['joint']} at t={worst['t_s']:.3f} s, "
                                          f"{abs(worst['value']):.3f} rad/s against {abs(worst['limit']):.3f}")
        problems.append(f"{output['velocity_violations']} velocity violations against the input's "
                        f"{given['velocity_violations']}{where}; first above: stage {first}")
    return problems


def check_actuators(summary: dict) -> None:
    """Raise :class:`~gaitfix.errors.CheckFailed` (exit 1) naming what :func:`actuator_regressions` finds."""
    problems = actuator_regressions(summary)
    if problems:
        raise CheckFailed("the compensation asks the actuators for more than its input: " + "; ".join(problems))
