"""A first Ctrl-C ends a solve as at its time limit (bounds and policy kept); a second aborts.

QA 5: Ctrl-C in ``kbsdm solve`` printed ``interrupted`` and threw the work
away, where ``pomdpsol`` stops and writes its policy.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planners.solvers import solve
from planners.solvers.base import stop_on_interrupt, stop_requested

MODELS = Path(__file__).resolve().parents[3].parent / "shared" / "models"
HALLWAY = MODELS / "Hallway.pomdp"
# C++ SARSOP's certified bounds on Hallway after 60 s (../shared/models/REFERENCE.md):
# any certified lower bound is at most its upper, any upper at least its lower
SARSOP_LOWER, SARSOP_UPPER = 0.994424, 1.20555


def _hallway():
    from engine.formats import load_model

    if not HALLWAY.exists():
        pytest.skip("../shared/models is absent")
    return load_model(HALLWAY)


@pytest.fixture
def default_sigint():
    """SIGINT as an interactive Python has it (a job started in the background,
    e.g. under nohup, inherits it ignored); restored after the test."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_first_interrupt_ends_the_solve_with_certified_bounds_and_a_policy(default_sigint) -> None:
    model = _hallway()
    reports = []

    def progress(p) -> None:
        reports.append(p)
        if len(reports) == 2:
            signal.raise_signal(signal.SIGINT)  # as a Ctrl-C at the terminal would

    notices = []
    with stop_on_interrupt(lambda: notices.append(1)):
        result = solve(model, "sarsop", timeout=600, progress=progress, clock="work")
        assert stop_requested()
    assert not stop_requested()  # cleared on leaving
    assert notices == [1]
    assert result.stopped.startswith("interrupted") and not result.converged
    assert result.elapsed < 60  # it stopped long before the 600 s limit
    # the bounds are those of a solve cut short: certified, around the reference
    assert result.lower <= SARSOP_UPPER and result.upper >= SARSOP_LOWER
    assert result.lower == pytest.approx(result.policy.value(model.initial), abs=1e-9)


def test_a_second_interrupt_aborts_at_once(default_sigint) -> None:
    model = _hallway()
    count = []

    def progress(p) -> None:
        count.append(p)
        signal.raise_signal(signal.SIGINT)  # twice: at the first two reports

    with pytest.raises(KeyboardInterrupt), stop_on_interrupt():
        # (the second report comes after the first has asked the solve to stop:
        # the final report of the stopped solve)
        solve(model, "sarsop", timeout=600, progress=progress, clock="work")
    assert not stop_requested()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_outside_the_context_ctrl_c_is_a_keyboard_interrupt(default_sigint) -> None:
    with pytest.raises(KeyboardInterrupt):
        solve(_hallway(), "sarsop", timeout=600, clock="work",
              progress=lambda p: signal.raise_signal(signal.SIGINT))


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_kbsdm_solve_saves_the_policy_and_prints_the_bounds_on_ctrl_c(tmp_path: Path) -> None:
    _hallway()
    out = tmp_path / "hallway.npz"
    exe = Path(sys.executable).with_name("kbsdm")
    # (the child gets SIGINT's default disposition: under nohup it inherits it
    # ignored, and Python then installs no Ctrl-C handler at all)
    proc = subprocess.Popen([str(exe), "solve", str(HALLWAY), "--timeout", "600", "--json",
                             "-o", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "COLUMNS": "100"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # wait for the first progress line (the solve is under way), then Ctrl-C
    assert proc.stderr is not None
    first = proc.stderr.readline()
    assert "lower" in first, first
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    report = json.loads(stdout)
    assert report["stopped"].startswith("interrupted")
    assert report["lower"] <= SARSOP_UPPER and report["upper"] >= SARSOP_LOWER
    assert "stopping the solve" in stderr
    from planners.policy_files import load_policy

    policy = load_policy(out, _hallway())
    assert np.isclose(policy.value(_hallway().initial), report["lower"], atol=1e-9)


def test_an_ignored_sigint_stays_ignored() -> None:
    # (review: a job started in the background ignores Ctrl-C on purpose; the
    # context installed its handler anyway and a stray SIGINT stopped the solve)
    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with stop_on_interrupt():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            signal.raise_signal(signal.SIGINT)
            assert not stop_requested()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)


def test_a_solve_that_ends_on_its_own_after_a_stop_is_not_called_interrupted(default_sigint) -> None:
    # (review: QMDP checks no clock; it ran to its end and was relabelled)
    from tiger_model import tiger

    with stop_on_interrupt():
        signal.raise_signal(signal.SIGINT)
        result = solve(tiger(), "qmdp", timeout=10)
    assert not result.stopped.startswith("interrupted")


def test_a_stop_asked_in_a_nested_context_stands_until_the_outermost_ends(default_sigint) -> None:
    # (review of session 19: leaving an inner context cleared the flag, so the
    # outer context's later solves ran on as if no Ctrl-C had come)
    from tiger_model import tiger

    with stop_on_interrupt():
        with stop_on_interrupt():
            signal.raise_signal(signal.SIGINT)
            assert stop_requested()
        assert stop_requested()
        # a solve started after the stop ends at once, as at its time limit
        result = solve(tiger(), "sarsop", timeout=600, gap=1e-9, clock="work")
        assert result.stopped.startswith("interrupted") and not result.converged
        # a second Ctrl-C in the outer context aborts
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
    assert not stop_requested()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
