"""Signals (gaitfix/signals.py, the CLI's main): SIGINT, SIGTERM, SIGHUP mid-run exit 128 + signal in one line,
with every temporary removed and no output half-written; real processes."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest
from processes import start_gaitfix, wait_for_handlers, wait_until
from robots import BIPED130

pytestmark = pytest.mark.slow  # gaitfix in subprocesses, signalled

SIGNALS = [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]


COMMANDS = {
    "compensate": lambda walk, out: ["compensate", walk, "--robot", BIPED130, "-o", out / "o.csv",
                                     "--report", out / "o.report.json"],
    "compensate-whole": lambda walk, out: ["compensate", walk, "--robot", BIPED130, "-o", out / "o.mcap",
                                           "--report", out / "o.report.json", "--plots", out / "plots"],
    "report": lambda walk, out: ["report", walk, "--robot", BIPED130, "--json", out / "r.json",
                                 "--plots", out / "plots", "--html", out / "r.html"],
}


@pytest.mark.parametrize("signum, code", SIGNALS, ids=lambda v: getattr(v, "name", str(v)))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_signal_mid_run_exits_128_plus_it_in_one_line_and_leaves_nothing(long_walk, tmp_path, command,
                                                                          signum, code):
    out = tmp_path / "out"
    out.mkdir()
    process = start_gaitfix(*COMMANDS[command](long_walk, out))
    wait_for_handlers(process)
    # Outputs are published together at the end (gaitfix/io/atomic.py): none shows while the command works.
    assert not wait_until(lambda: any(out.iterdir()), timeout=1.5)
    process.send_signal(signum)
    stdout, stderr = process.communicate(timeout=30)
    assert (process.returncode, stderr) == (code, f"gaitfix: interrupted ({signal.Signals(signum).name})\n")
    assert sorted(out.rglob("*")) == []  # all or nothing: no output, no temporary, no folder it made
    assert sorted(long_walk.parent.iterdir()) == [long_walk]  # nothing beside the input either


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


def test_cleanup_after_a_signal_is_not_interrupted_by_the_next():
    result = _python(
        "import os, signal\n"
        "from gaitfix.signals import Interrupted, raise_on_signals\n"
        "raise_on_signals()\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "    signal.pause()\n"
        "except Interrupted as first:\n"
        "    os.kill(os.getpid(), signal.SIGINT)  # a second Ctrl-C while cleaning up\n"
        "    os.kill(os.getpid(), signal.SIGHUP)\n"
        "    print('cleaned up after', first.signum)\n")
    assert (result.returncode, result.stdout, result.stderr) == (0, f"cleaned up after {signal.SIGTERM}\n", "")


def test_an_ignored_signal_stays_ignored():
    result = _python(
        "import os, signal\n"
        "signal.signal(signal.SIGHUP, signal.SIG_IGN)  # nohup\n"
        "from gaitfix.signals import raise_on_signals\n"
        "raise_on_signals()\n"
        "os.kill(os.getpid(), signal.SIGHUP)\n"
        "print(signal.getsignal(signal.SIGHUP) is signal.SIG_IGN)\n")
    assert (result.returncode, result.stdout) == (0, "True\n")


def test_a_signal_is_a_keyboard_interrupt_with_its_exit_code():
    from gaitfix import signals

    error = signals.Interrupted(signal.SIGTERM)
    assert isinstance(error, KeyboardInterrupt)
    assert (signals.exit_code(error), signals.message(error)) == (143, "interrupted (SIGTERM)")
    assert (signals.exit_code(KeyboardInterrupt()), signals.message(KeyboardInterrupt())) == (130, "interrupted (SIGINT)")
