"""Model-compiler diagnostics from QA round 16 (findings F1-F11).

Each test writes a small KB into ``tmp_path``: ``BASE`` below plus the lines
under test, so the expected line numbers are counted from ``BASE`` (7 lines)
and the expected columns from the text the test appends.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.compile import check_kb, compile_kb
from engine.errors import EngineError

#: Two factors (a: 1, 2; b: x, y), one terminal state, three actions.
BASE = """\
factor(a). value(a, (1; 2)).
factor(b). value(b, (x; y)).
terminal(end).
action(push; wait; quit).
observation(hi; none).
observes(A, hi) :- action(A), not holds(end).   observes(A, none) :- action(A), holds(end).
discount("0.95").  terminates(quit).
"""
BASE_LINES = 7


def _kb(tmp_path: Path, text: str, base: str = BASE) -> Path:
    kb = tmp_path / "kb"
    kb.mkdir(exist_ok=True)
    (kb / "model.lp").write_text(base + text)
    return kb


def _where(kb: Path, line: int, columns: str) -> str:
    return f"{kb / 'model.lp'}:{line}:{columns}"


def _single(kb: Path) -> EngineError:
    """The one problem ``check_kb`` finds; ``compile_kb`` must raise the same."""
    problems = check_kb(kb)
    assert len(problems) == 1, [p.render() for p in problems]
    with pytest.raises(EngineError) as err:
        compile_kb(kb)
    assert err.value.first_line() == problems[0].first_line()
    return problems[0]


# -- F4: every state removed by the constraints ------------------------------

def test_constraints_excluding_every_assignment_are_named_with_a_special_state(
    tmp_path: Path,
) -> None:
    # before: "initial probabilities of the special states exceed 1", no location
    # (and no initial(S, P) in the KB)
    kb = _kb(tmp_path, ":- holds(a, 1). :- holds(a, 2).\n")
    e = _single(kb)
    line = BASE_LINES + 1
    # columns: `:- holds(a, 1).` is 1-16, the second constraint 17-32
    assert e.first_line() == (
        f"{_where(kb, line, '1-16')}: error: the constraints exclude every assignment "
        "of the factors (only special states are left)"
    )
    assert [str(n.span) for n in e.notes] == [_where(kb, line, "17-32")]
    assert e.hint and "at least one assignment" in e.hint


def test_constraints_excluding_every_state_are_located(tmp_path: Path) -> None:
    # before: "the constraints exclude every state" with no location
    base = BASE.replace("terminal(end).", "").replace(
        "observes(A, none) :- action(A), holds(end).", "").replace("terminates(quit).", "")
    kb = _kb(tmp_path, ":- holds(a, 1).\n:- holds(a, 2).\n", base=base)
    e = _single(kb)
    assert e.first_line() == (
        f"{_where(kb, BASE_LINES + 1, '1-16')}: error: the constraints exclude every state"
    )
    assert [str(n.span) for n in e.notes] == [_where(kb, BASE_LINES + 2, "1-16")]


def test_a_model_of_special_states_only_needs_their_initial_mass(tmp_path: Path) -> None:
    # no factor: the special states are the whole model; their initial mass (0 here,
    # nothing given) was reported as "exceed 1"
    kb = _kb(tmp_path, "", base='terminal(end). action(w). observation(o). observes(w, o).\n'
             'discount("0.9").\n')
    e = _single(kb)
    assert e.first_line() == (
        "error: initial probabilities of the special states sum to 0, not 1 "
        "(the model has no other state)"
    )
