"""Worker processes (gaitfix/cli/pool.py): results in order, a dead worker costs only its item (run again alone, in a
fresh worker), an exception in the parent stops every worker; real processes running the functions below."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from processes import alive

from gaitfix.cli.pool import WorkerLost, map_in_processes

pytestmark = pytest.mark.slow  # worker processes


def square(x: int) -> int:
    return x * x


def die(item: tuple[str, str]):
    """Item (name, folder): ``folder/name.running`` while it runs; 'die once' kills its worker the first time,
    'die always' every time; the result: the name, the worker and the other items running meanwhile."""
    name, folder = item
    marker, tried = Path(folder) / f"{name}.running", Path(folder) / f"{name}.tried"
    marker.touch()
    try:
        if name == "die always" or (name == "die once" and not tried.exists()):
            tried.touch()
            marker.unlink()  # no finally after SIGKILL
            os.kill(os.getpid(), signal.SIGKILL)
        time.sleep(0.3)
        return name, os.getpid(), sorted(p.name for p in Path(folder).glob("*.running") if p != marker)
    finally:
        marker.unlink()


def test_results_in_item_order():
    assert map_in_processes(square, list(range(7)), workers=3) == [x * x for x in range(7)]


def test_a_killed_worker_costs_only_its_item_run_again_alone_in_a_fresh_worker(tmp_path):
    names = ["a", "die once", "b", "c", "die always", "d"]
    done = []
    outcomes = map_in_processes(die, [(name, str(tmp_path)) for name in names], workers=2,
                                on_done=lambda index, outcome: done.append(index))
    assert sorted(done) == list(range(len(names)))
    assert outcomes[4] == WorkerLost(-signal.SIGKILL) and outcomes[4].cause == "killed by SIGKILL"
    results = {outcome[0]: outcome for i, outcome in enumerate(outcomes) if i != 4}
    assert sorted(results) == ["a", "b", "c", "d", "die once"]
    assert results["die once"][2] == []  # run again alone
    others = {pid for name, pid, _ in results.values() if name != "die once"}
    assert results["die once"][1] not in others  # in a fresh worker


def interrupt_parent(item: int) -> int:
    if item == 0:
        os.kill(os.getppid(), signal.SIGINT)
    time.sleep(5)  # the others would run on
    return os.getpid()


def test_an_exception_in_the_parent_stops_every_worker_at_once():
    pids = []
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        map_in_processes(interrupt_parent, list(range(6)), workers=3,
                         on_done=lambda index, outcome: pids.append(outcome))
    assert time.monotonic() - started < 5  # not waited for
    assert pids == []
    assert not [pid for pid in _spawned_children() if alive(pid)]


def _spawned_children() -> list[int]:
    from processes import workers

    return sorted(workers(os.getpid()))
