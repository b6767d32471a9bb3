"""The rest after the input: the models brought back to rest, the output cut where they are.

The output starts and ends at rest: the stages run on the input followed by rest (copies of its last
sample; :data:`REST_TRIES`: 3 s, and if the models are not back at rest within that, the same run
continued over more rest up to :data:`MAX_PAD`), and the output keeps the rest after which every model
state and rate is back near zero (none if they already are at the input's end);
:attr:`~gaitfix.compensation.stages.Compensation.padded_s` says how much.
"""

from __future__ import annotations

import numpy as np

from gaitfix.compensation.apply import Modification, declared_zmp
from gaitfix.compensation.stages import Stage
from gaitfix.compensation.steps import MARGIN
from gaitfix.dynamics.centroidal import Dynamics, evaluate_blocks
from gaitfix.errors import DivergenceError
from gaitfix.timing import section

REST_DISPLACEMENT = 1e-4
"""[m, rad] Model states this close to 0 at the last sample count as at rest."""
REST_RATE = 1e-5
"""[m/s, rad/s] Model rates this close to 0 at the last sample count as at rest."""
PAD_RESOLUTION = 0.5
"""[s] Rest is added in multiples of this."""
MAX_PAD = 6.0
"""[s] At most this much rest is added."""
REST_TRIES = (3.0, MAX_PAD)
"""[s] Rest the stages reach, in turn, until the models come to rest within one (:func:`run_with_rest`):
the first by a run from the start, each next one by continuing that run over more rest."""
BEYOND = 4
"""Samples run beyond a try's rest, so that the samples kept see rest after them, not the run's end:
the last samples' velocities and momentum rates (central differences) and the passes' use of them
reach that far. A continuation goes on from :data:`~gaitfix.compensation.steps.MARGIN` samples before
the try's end, which the run's end does not reach."""


def ends_at_rest(stages: dict, dt: float) -> bool:
    """Whether the models are at rest at the end of the last of ``stages`` (name to
    :class:`~gaitfix.compensation.stages.Stage`, as :func:`run_with_rest` cut them)."""
    return at_rest(list(stages.values())[-1].modification, dt)


def at_rest(modification: Modification, dt: float) -> bool:
    """Whether the total pendulum and flywheel states and rates are back near zero at the last sample."""
    states = np.concatenate([modification.pendulum[-2:], modification.flywheel[-2:]], axis=1)
    rates = (states[-1] - states[-2]) / dt
    return bool(np.all(np.abs(states[-1]) < REST_DISPLACEMENT) and np.all(np.abs(rates) < REST_RATE))


def run_with_rest(run, original: int, dt: float, robot, tries: tuple[float, ...] = None) -> tuple[dict, float]:
    """The stages of the input followed by the shortest rest after which the models are at rest.

    ``run(stop, snapshot)`` runs the stages on rows ``[0, stop)``: the ``original`` input samples
    followed by rest; ``run(stop, snapshot, (seam, carried))`` continues such a run whose
    ``snapshot`` was ``seam``: it runs rows ``[max(seam − MARGIN, 0), stop)``
    (:data:`~gaitfix.compensation.steps.MARGIN`) with the loops from row ``seam`` on from
    ``carried``, rows from ``seam`` on equal to those of a run from row 0 (the stages are causal).
    Both return the stages (row 0 the first row run) and what a continuation from row ``snapshot``
    takes (per loop pass a :class:`~gaitfix.compensation.steps.Carry`).

    The first rest of ``tries`` [s] (default :data:`REST_TRIES`) is run from row 0, each next one
    by continuing the run before it from ``MARGIN`` samples before its end; each reaches its rest
    and :data:`BEYOND` samples more. The rest kept is the first multiple of
    :data:`PAD_RESOLUTION` after which the models are at rest (the whole of the last try if they
    never are), and the stages are cut there (:func:`trimmed`). A divergence in a continuation
    is raised as a run from row 0 to that rest raises it (that run is made then).

    Returns the stages and the rest kept [s].
    """
    stages, after = None, None
    for rest in tries or REST_TRIES:
        stop = original + int(round(rest / dt)) + BEYOND
        seam = max(stop - MARGIN, 0)  # where a continuation goes on from
        if after is None:
            stages, carry = run(stop, seam)
        else:
            try:
                more, carry = run(stop, seam, after)
            except DivergenceError:  # reported as the whole run reports it
                stages, carry = run(stop, seam)
            else:
                stages = _joined(robot, stages, more, after[0], min(after[0], MARGIN))
        kept = rest_needed(list(stages.values())[-1].modification, dt, original, rest)
        if kept is not None:
            break
        after = (seam, carry)
    else:
        kept = rest  # never at rest: the whole of the last try
    with section("stage.trim"):
        return trimmed(robot, stages, original + int(round(kept / dt))), kept


def _joined(robot, stages: dict, following: dict, seam: int, offset: int) -> dict:
    """Each stage's rows before ``seam`` followed by the rows of its continuation ``following``
    (whose row ``offset`` is row ``seam``)."""
    out = {}
    for name, stage in stages.items():
        more = following[name]
        support = None if None in (stage.support, more.support) else stage.support[:seam] + more.support[offset:]
        out[name] = Stage(stage.pattern.rows(0, seam).then(more.pattern.rows(offset)),
                          stage.dynamics.rows(0, seam).then(more.dynamics.rows(offset)),
                          stage.modification.rows(0, seam).then(more.modification.rows(offset)), robot, support)
    return out


def trimmed(robot, stages: dict, count: int) -> dict:
    """The stages cut to their first ``count`` samples, each re-measured (its report is the cut pattern's).

    The cut falls in the rest where the models are back at rest, so the loops (causal) and the
    refinement (whose solution has decayed there) are unchanged before it.
    """
    low = max(count - 4, 0)
    ends = dict(zip(stages, cut_ends(robot, list(stages.values()), low, count)))
    out = {}
    for name in list(stages):
        stage = stages.pop(name)  # copies below: the long stage's memory goes as soon as it is cut
        head = stage.pattern.head(count)
        motion = stage.modification.rows(0, count)
        dynamics = stage.dynamics.rows(0, count - 2).then(ends[name].rows(count - 2 - low))
        if "zmp0_x" in head.columns:  # the declared ZMP uses the cut pattern's own F_z (computed: no checks)
            head = head.replaced(**declared_zmp(head, dynamics.force[:, 2]))
            dynamics = dynamics.about(head.zmp)
        out[name] = Stage(head, dynamics, motion, robot, None if stage.support is None else stage.support[:count])
    return out


def cut_ends(robot, stages: list, low: int, count: int) -> list[Dynamics]:
    """The dynamics of rows ``low`` … ``count − 1`` of each stage's pattern cut after ``count`` samples.

    Only the last two samples' derivatives see the cut (copies of the last sample after it):
    :func:`trimmed` re-evaluates them from the four last samples (``low = count − 4``, fewer in a
    shorter pattern) and keeps the rows before. All the stages' end rows are evaluated in one
    :func:`~gaitfix.dynamics.centroidal.evaluate_blocks` call, each block padded on its own: equal to
    the :func:`~gaitfix.dynamics.centroidal.evaluate` of each stage's rows (exactly).
    """
    dt = stages[0].pattern.rows(low, count).dt  # the stages share their time column
    return evaluate_blocks(robot, [stage.dynamics.q[low:count] for stage in stages],
                           [stage.pattern.rows(low, count).zmp for stage in stages], dt)


def rest_needed(modification: Modification, dt: float, original: int, rest: float) -> float | None:
    """Rest [s] (at most ``rest``) after the ``original`` samples after which the models are at rest, or None."""
    for extra in np.arange(0.0, rest + 1e-9, PAD_RESOLUTION):
        end = original + int(round(extra / dt))
        if at_rest(modification.rows(end - 2, end), dt):  # its last two rows
            return float(extra)
    return None
