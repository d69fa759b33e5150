"""Tests for engine.asp: the clingo adapter, its diagnostics and externals."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import clingo
import pytest

from engine.asp import AspProgram, check_text, parse_atom, parse_message
from engine.errors import (
    EngineError,
    EngineWarning,
    KBGroundingError,
    KBSyntaxError,
    KnowledgeError,
    UnknownName,
)

REPO = Path(__file__).resolve().parents[2]
CASES = sorted((REPO / "tests" / "kb" / "cases").glob("asp_*.lp"))


def names(bindings: list[dict[str, clingo.Symbol]], var: str = "X") -> list[str]:
    return [str(b[var]) for b in bindings]


# --------------------------------------------------------------- golden cases
def _expectation(path: Path) -> tuple[str, str]:
    for line in path.read_text().splitlines():
        m = re.match(r"% expect-asp: (error|warning) (.*)$", line)
        if m:
            return m[1], m[2]
    raise AssertionError(f"{path} has no `% expect-asp:` header")


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_golden_case(case: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each case file states the verbatim first line clingo's message becomes."""
    monkeypatch.chdir(REPO)
    kind, expected = _expectation(case)
    relative = case.relative_to(REPO)
    if kind == "error":
        with pytest.raises(KnowledgeError) as info:
            AspProgram([relative]).ground()
        assert info.value.first_line() == expected
    else:
        with pytest.warns(EngineWarning) as record:
            program = AspProgram([relative])
            program.ground()
        assert expected in [str(w.message) for w in record]
        assert program.warnings == [expected]


def test_golden_cases_present() -> None:
    assert {c.name for c in CASES} >= {
        "asp_missing_period.lp",
        "asp_unsafe_variable.lp",
        "asp_script_block.lp",
    }


# ---------------------------------------------------------------- diagnostics
def test_missing_period_hint_names_previous_line(tmp_path: Path) -> None:
    kb = tmp_path / "kb.lp"
    kb.write_text("a.\nb :- a\nc.\n")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert (
        info.value.first_line()
        == f"{kb}:3:1-2: error: syntax error, unexpected <IDENTIFIER>"
    )
    assert info.value.hint == "line 2 does not end with `.`; is a period missing there?"
    assert "parsing failed" not in info.value.render()


def test_unsafe_variable_details_and_note(tmp_path: Path) -> None:
    kb = tmp_path / "kb.lp"
    kb.write_text("q.\np(X) :- q.\n")
    program = AspProgram([kb])
    with pytest.raises(KBGroundingError) as info:
        program.ground()
    err = info.value
    assert err.first_line() == f"{kb}:2:1-11: error: unsafe variables in:"
    assert err.details == ("p(X) :- q.",)  # as written (clingo echoed `p(X):-[#inc_base];q.`)
    assert [n.render() for n in err.notes] == [f"{kb}:2:3-4: note: 'X' is unsafe"]
    # The control is unusable after a failed ground; say so instead of "parsing failed".
    with pytest.raises(
        KnowledgeError, match="unusable after an earlier grounding error"
    ):
        program.answer_sets()


def test_added_text_reported_under_callers_label() -> None:
    program = AspProgram()
    with pytest.raises(KBSyntaxError) as info:
        program.add("a.\nb :- a\nc.\n", label="facts.lp")
    assert (
        info.value.first_line()
        == "facts.lp:3:1-2: error: syntax error, unexpected <IDENTIFIER>"
    )
    assert (
        "<block>" not in info.value.render() and "<string>" not in info.value.render()
    )


def test_grounding_error_in_added_text_uses_label() -> None:
    program = AspProgram()
    program.add("q.\np(X) :- q.\n", label="<input>")
    with pytest.raises(KBGroundingError) as info:
        program.ground()
    assert info.value.first_line() == "<input>:2:1-11: error: unsafe variables in:"
    assert [n.render() for n in info.value.notes] == [
        "<input>:2:3-4: note: 'X' is unsafe"
    ]


def test_several_errors_each_shown_in_full(tmp_path: Path) -> None:
    kb = tmp_path / "kb.lp"
    kb.write_text("p(X, Y) :- q(X).\nq(1).\nr(Z) :- not s(Z).\n")
    with pytest.raises(KBGroundingError) as info:
        AspProgram([kb]).ground()
    assert info.value.first_line() == f"{kb}:1:1-17: error: unsafe variables in:"
    # (before: the second error's first line was a detail of the first, its rule
    # text and note lost)
    assert info.value.render().splitlines() == [
        f"{kb}:1:1-17: error: unsafe variables in:",
        "  p(X, Y) :- q(X).",  # as written
        f"{kb}:1:6-7: note: 'Y' is unsafe",
        f"{kb}:3:1-18: error: unsafe variables in:",
        "  r(Z) :- not s(Z).",
        f"{kb}:3:3-4: note: 'Z' is unsafe",
    ]


def test_info_message_is_a_warning_not_an_error() -> None:
    with pytest.warns(EngineWarning, match="atom does not occur in any rule head: c"):
        program = AspProgram(program="a.\nb :- c.\n")
        program.ground()
    assert program.answer_sets() == [frozenset({clingo.Function("a")})]


def test_script_block_refused_in_included_file(tmp_path: Path) -> None:
    (tmp_path / "inc.lp").write_text("b.\n  #script (python)\nimport os\n#end.\n")
    main = tmp_path / "main.lp"
    main.write_text('a.\n#include "inc.lp".\n')
    with pytest.raises(KnowledgeError) as info:
        AspProgram([main])
    assert info.value.first_line() == (
        f"{tmp_path / 'inc.lp'}:2:3: error: #script blocks are not allowed in knowledge files"
    )
    assert "--allow-scripts" in (info.value.hint or "")


def test_script_in_added_text_refused() -> None:
    with pytest.raises(KnowledgeError, match=r"^<input>:1:1: error: #script blocks"):
        AspProgram().add("#script (python)\nimport os\n#end.\n")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(EngineError) as info:
        AspProgram([tmp_path / "nope.lp"])
    assert (
        info.value.first_line()
        == f"{tmp_path / 'nope.lp'}: error: no such knowledge file or folder"
    )


def test_parse_message_splits_clingo_text() -> None:
    span, kind, message, details, notes = parse_message(
        "kb.lp:1:1-11: error: unsafe variables in:\n  p(X):-[#inc_base];q.\nkb.lp:1:3-4: note: 'X' is unsafe\n"
    )
    assert (str(span), kind, message) == (
        "kb.lp:1:1-11",
        "error",
        "unsafe variables in:",
    )
    assert details == ["p(X):-q."]
    assert [str(n.span) for n in notes] == ["kb.lp:1:3-4"]
    span, *_ = parse_message("kb.lp:2:1-3:6: error: x\n")
    assert str(span) == "kb.lp:2:1-3:6"


# ------------------------------------------------------------------- solving
PROGRAM = """
item(coffee). item(tea). item(phone).
drink(coffee). drink(tea).
{ wants(X) : item(X) } = 1.
#show wants/1.
"""


def test_answer_sets_brave_cautious() -> None:
    program = AspProgram(program=PROGRAM)
    sets = program.answer_sets()
    # The choice rule picks exactly one of three items: three answer sets.
    assert len(sets) == 3
    assert len(program.answer_sets(limit=2)) == 2
    wants = {s for a in sets for s in a if s.name == "wants"}
    assert {str(s) for s in wants} == {"wants(coffee)", "wants(tea)", "wants(phone)"}
    # #show is ignored: every answer set has all atoms, so the facts are cautious.
    cautious = program.cautious()
    assert clingo.parse_term("item(coffee)") in cautious
    assert not any(s.name == "wants" for s in cautious)
    assert {str(s) for s in program.brave() if s.name == "wants"} == {
        "wants(coffee)",
        "wants(tea)",
        "wants(phone)",
    }


def test_query_variables_and_ground_patterns() -> None:
    program = AspProgram(program=PROGRAM)
    assert names(program.query("item(X)")) == ["coffee", "phone", "tea"]
    assert names(program.query("?- item(X), not drink(X).")) == ["phone"]
    assert program.query("item(coffee)") == [{}]
    assert program.query("item(cake)") == []
    assert program.query("wants(X)") == []  # no item is wanted in every answer set
    assert names(program.query("wants(X)", mode="brave")) == ["coffee", "phone", "tea"]
    pairs = program.query("drink(X), item(Y), X != Y")
    assert [(str(b["X"]), str(b["Y"])) for b in pairs] == [
        ("coffee", "phone"),
        ("coffee", "tea"),
        ("tea", "coffee"),
        ("tea", "phone"),
    ]
    # Variables local to an aggregate are not answers.
    counted = program.query("N = #count { X : drink(X) }")
    assert [b["N"].number for b in counted] == [2]


def test_queries_do_not_change_answer_sets() -> None:
    program = AspProgram(program=PROGRAM)
    before = program.answer_sets()
    program.query("item(X)")
    program.query("wants(X)", mode="brave")
    assert sorted(map(sorted, program.answer_sets())) == sorted(map(sorted, before))
    assert all(not s.name.startswith("__") for a in program.answer_sets() for s in a)


def test_bad_queries_leave_program_usable() -> None:
    program = AspProgram(program=PROGRAM)
    with pytest.raises(KBSyntaxError) as info:
        program.query("item(X")
    assert (
        info.value.first_line()
        == "<query>:1:7: error: syntax error, unexpected end of query, expecting ) or ;"
    )
    with pytest.raises(KBGroundingError) as unsafe:
        program.query("item(X), not drink(Y)")
    assert unsafe.value.first_line() == "<query>:1:1-22: error: unsafe variables in:"
    assert [n.render() for n in unsafe.value.notes] == [
        "<query>:1:20-21: note: 'Y' is unsafe"
    ]
    with pytest.raises(UnknownName):
        program.query("item(X)", mode="sometimes")
    with pytest.warns(
        EngineWarning, match=r"<query>:1:\d+-\d+: warning: atom does not occur"
    ):
        assert program.query("nothing(X)") == []
    assert names(program.query("item(X)")) == ["coffee", "phone", "tea"]


def test_inconsistent_program() -> None:
    program = AspProgram(program="a. :- a.")
    assert program.answer_sets() == []
    with pytest.raises(KnowledgeError, match="no answer set"):
        program.query("a")


def test_atoms_and_facts_and_signatures() -> None:
    program = AspProgram(program=PROGRAM)
    assert [str(s) for s in program.atoms("drink", 1)] == [
        "drink(coffee)",
        "drink(tea)",
    ]
    assert [str(s) for s in program.facts("item", 1)] == [
        "item(coffee)",
        "item(phone)",
        "item(tea)",
    ]
    assert ("wants", 1) in program.signatures()


def test_parts_with_parameters() -> None:
    program = AspProgram(program="#program step(t). at(t).")
    program.ground([("base", ()), ("step", (1,)), ("step", (2,))])
    assert [str(s) for s in program.atoms("at", 1)] == ["at(1)", "at(2)"]
    program.add("seen(t).", name="obs", params=("t",))
    program.ground([("obs", ("a",))])
    assert program.query("seen(a)") == [{}]


# ----------------------------------------------------------------- externals
def test_assign_external_changes_model_without_grounding(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    program = AspProgram(
        program="item(coffee). item(tea). #external here(X) : item(X).\n"
        "deliverable(X) :- item(X), here(X).\n"
    )
    program.ground()
    grounds: list[object] = []
    monkeypatch.setattr(program.control, "ground", lambda *a, **k: grounds.append(a))
    assert program.atoms("deliverable", 1) == []
    program.assign_external("here(coffee)", True)
    assert [str(s) for s in program.atoms("deliverable", 1)] == ["deliverable(coffee)"]
    program.assign_external(clingo.parse_term("here(tea)"), True)
    program.assign_external("here(coffee).", False)
    assert [str(s) for s in program.atoms("deliverable", 1)] == ["deliverable(tea)"]
    assert grounds == []  # no re-grounding happened
    # Free (None): both values are possible, so it is brave but not cautious.
    program.assign_external("here(coffee)", None)
    assert [str(s) for s in program.atoms("deliverable", 1, mode="brave")] == [
        "deliverable(coffee)",
        "deliverable(tea)",
    ]
    assert [str(s) for s in program.atoms("deliverable", 1)] == ["deliverable(tea)"]
    program.release_external("here(tea)")
    assert program.atoms("deliverable", 1) == []
    assert not program.is_external("here(tea)")
    assert program.is_external("here(coffee)")


def test_parameters_are_facts_before_grounding() -> None:
    # ``#external param(N, V)`` read as run-time parameters (engine/parameters.py), as the
    # model compiler reads them: the values set are true, the others false, before
    # grounding.  Left free, the grounder builds every pair: 20 x 20 = 400 `pair` atoms.
    text = "p(1..20). #external param(q, P) : p(P). pair(P, Q) :- param(q, P), param(q, Q).\n"
    free = AspProgram(program=text)
    free.ground()
    assert len(list(free.control.symbolic_atoms.by_signature("pair", 2))) == 400
    unset = AspProgram(program=text, parameters={})
    unset.ground()
    assert len(list(unset.control.symbolic_atoms.by_signature("pair", 2))) == 0
    assert unset.query("param(q, X)") == [] and not unset.is_external("param(q, 1)")
    two = AspProgram(program=text, parameters={"q": ["3", "5"]})
    assert sorted(str(b["X"]) for b in two.query("param(q, X)")) == ["3", "5"]
    assert len(list(two.control.symbolic_atoms.by_signature("pair", 2))) == 4
    # a value the program does not declare, and an unknown name, each named
    with pytest.raises(UnknownName) as info:
        AspProgram(program=text, parameters={"q": "21", "r": "1"}).ground()
    assert info.value.first_line() == "error: parameter `q` cannot be `21`"
    assert info.value.details == ("error: unknown parameter `r`",)
    # an external of another shape stays an external
    other = AspProgram(program="#external here(a).\n", parameters={})
    other.ground()
    assert other.is_external("here(a)")


def test_assign_unknown_external() -> None:
    program = AspProgram(program="item(coffee).")
    with pytest.raises(UnknownName) as info:
        program.assign_external("item(coffee)", True)
    assert (
        info.value.first_line()
        == "error: `item(coffee)` is not an external atom of the knowledge base"
    )
    with pytest.raises(EngineError, match="is not a ground atom"):
        program.assign_external("item(X", True)


def test_arguments_passed_to_clingo() -> None:
    program = AspProgram(program="n(N) :- N = k.", arguments=["--const", "k=3"])
    assert [s.arguments[0].number for s in program.atoms("n", 1)] == [3]


def test_no_warning_for_clean_program() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        AspProgram(program=PROGRAM).answer_sets()


def test_a_huge_atom_is_shortened_in_a_warning() -> None:
    """Reference (QA 16c, #6): a 200,000-character query atom was echoed whole
    in clingo's warning (about 200 KB on stderr); the echoed text is cut to
    its first 80 characters (engine.asp._ECHO_LIMIT), then `…` and its length."""
    program = AspProgram(program="a.")
    atom = "x" * 200_000
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert program.query(atom) == []  # no answer: `x...` is in no rule head
    messages = [str(w.message) for w in caught]
    assert messages == [
        "<query>:1:1-200001: warning: atom does not occur in any rule head: "
        + "x" * 80 + "… (200000 characters)"
    ]
    assert program.warnings == messages


def test_a_short_atom_is_shown_whole_in_a_warning() -> None:
    program = AspProgram(program="a.")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        program.query("q(y)")
    assert [str(w.message) for w in caught] == [
        "<query>:1:1-5: warning: atom does not occur in any rule head: q(y)"
    ]


class _LateStartHandle:
    """A solve handle whose search thread ignores the first cancels.

    clingo drops a cancel that arrives before its search thread has started;
    this stand-in drops the first ``lost`` cancels the same way and finishes
    only after a later one.
    """

    def __init__(self, lost: int) -> None:
        self.lost = lost
        self.cancels = 0

    def cancel(self) -> None:
        self.cancels += 1

    def wait(self, timeout: float | None = None) -> bool:
        return self.cancels > self.lost


def test_an_interrupt_repeats_a_cancel_that_was_lost() -> None:
    from engine.asp import _cancel

    handle = _LateStartHandle(lost=2)
    _cancel(handle)  # returns only once the search reports it has stopped
    assert handle.cancels == 3


def test_a_cancelled_hard_search_stops() -> None:
    """Ctrl-C on a real pigeonhole search (12 pigeons, 11 holes: minutes)."""
    import _thread
    import signal
    import threading

    program = AspProgram()
    program.add(
        "pigeon(1..12). hole(1..11).\n"
        "1 { in(P, H) : hole(H) } 1 :- pigeon(P).\n"
        ":- in(P1, H), in(P2, H), P1 < P2.\n",
        label="pigeons.lp",
    )
    # A runner started in the background (``cmd &``) may ignore SIGINT;
    # interrupt_main then does nothing, so install Python's own handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            program.answer_sets(limit=1)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)


def test_an_interrupted_grounding_stops_at_once_and_leaves_the_program_unusable() -> None:
    """Ctrl-C during a long grounding (64 million rule instances, none true: about
    4 s here, in little memory)."""
    import _thread
    import signal
    import threading
    import time

    program = AspProgram()
    program.add("p(1..400). q(X) :- p(X), p(Y), p(Z), X + Y + Z < 0.\n", label="triples.lp")
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    timer.start()
    start = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            program.ground()
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    # heard at once, not after the grounder's end (before: only then)
    assert time.monotonic() - start < 2.0
    with pytest.raises(KnowledgeError, match="unusable") as err:
        program.answer_sets(limit=1)
    assert "grounding was interrupted" in str(err.value)


# ------------------------------------------------ text clingo cannot read (D1, D9)
# Reference behaviour: clingo names and numbers are ASCII and its integers
# 32-bit.  Before this check, a non-ASCII name made clingo's Python binding
# raise UnicodeDecodeError from its message callback ("PANIC: exception in
# nothrow scope"), and `x(99999999999).` was read as x(1215752191).  Now both
# are kbsdm syntax errors at the offending character or literal.
@pytest.mark.parametrize(
    "text",
    [
        'item("café").',
        "item(a). % café",
        "%* café %* nested *% still a comment *% item(a).",
        'item("say \\"é\\"").',
        "item(a).\n#script (python)\n# café\n#end.\n",
        "x(2147483647). y(-2147483648). z(X) :- X = -2147483648.",
    ],
    ids=["string", "line-comment", "nested-block", "escaped-quote", "script", "int32-edges"],
)
def test_check_text_accepts_non_ascii_in_strings_and_comments(text: str) -> None:
    assert check_text(text, "x.lp") == []


@pytest.mark.parametrize(
    ("text", "first_line"),
    [
        ("item(café).", "x.lp:1:9-10: error: unexpected character 'é' (U+00E9)"),
        ('a.\n"open b(é).', "x.lp:2:9-10: error: unexpected character 'é' (U+00E9)"),
        ("x(99999999999).", "x.lp:1:3-14: error: integer 99999999999 is out of range"),
        ("x(0x80000000).", "x.lp:1:3-13: error: integer 0x80000000 is out of range"),
        ("x(-2147483649).", "x.lp:1:3-14: error: integer -2147483649 is out of range"),
        ("p(X) :- X = 3-2147483648.", "x.lp:1:15-25: error: integer 2147483648 is out of range"),
        ("item(caf\udce9).", "x.lp:1:9-10: error: unexpected byte 0xe9 (the text is not UTF-8)"),
    ],
    ids=["utf8", "after-unterminated-quote", "big", "hex", "negative", "binary-minus", "surrogate"],
)
def test_check_text_refuses_what_clingo_cannot_read(text: str, first_line: str) -> None:
    with pytest.raises(KBSyntaxError) as info:
        check_text(text, "x.lp")
    assert info.value.first_line() == first_line
    assert info.value.hint


# Reference (QA 16c, #5): a NUL byte in a .lp gave "lexer error, unexpected"
# with nothing after (clingo prints the byte, which ends its message), and
# clingo stops reading at a NUL even in a comment (`b.` after it was lost);
# \f and \v are no white space for clingo either.  Each is named by its code.
@pytest.mark.parametrize(
    ("text", "first_line"),
    [
        ("item(a).\x00\nitem(b).", "x.lp:1:9-10: error: unexpected character U+0000"),
        ("a. % c\x00\nb.", "x.lp:1:7-8: error: unexpected character U+0000"),
        ('a("x\x00").', "x.lp:1:5-6: error: unexpected character U+0000"),
        ("a. %* \x00 *%", "x.lp:1:7-8: error: unexpected character U+0000"),
        ("a.\x0c\nb.", "x.lp:1:3-4: error: unexpected character U+000C"),
        ("a.\x0b\nb.", "x.lp:1:3-4: error: unexpected character U+000B"),
        ("a(\x07).", "x.lp:1:3-4: error: unexpected character U+0007"),
        ("a.\x7f", "x.lp:1:3-4: error: unexpected character U+007F"),
    ],
    ids=["nul", "nul-in-comment", "nul-in-string", "nul-in-block", "form-feed",
         "vertical-tab", "bell", "delete"],
)
def test_control_characters_are_named_by_code(text: str, first_line: str) -> None:
    with pytest.raises(KBSyntaxError) as info:
        check_text(text, "x.lp")
    assert info.value.first_line() == first_line
    assert "control characters" in (info.value.hint or "")


def test_control_characters_clingo_takes_are_accepted() -> None:
    # clingo reads tab, CR and a control character inside a string (checked
    # with clingo 5: `a("x\x07y").` is an atom)
    assert check_text('a.\tb.\r\nc("x\x07y"). % \x07', "x.lp") == []


def test_nul_byte_in_file_is_located(tmp_path: Path) -> None:
    kb = tmp_path / "a.lp"
    kb.write_bytes(b"sort(item).\nitem(a).\x00\nitem(b).\n")  # NUL at line 2, column 9
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert info.value.first_line() == f"{kb}:2:9-10: error: unexpected character U+0000"


def test_non_ascii_name_in_file_is_a_located_syntax_error(tmp_path: Path) -> None:
    kb = tmp_path / "utf.lp"
    kb.write_text("item(café).\n", encoding="utf-8")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert info.value.first_line() == f"{kb}:1:9-10: error: unexpected character 'é' (U+00E9)"
    assert "quoted string" in (info.value.hint or "")


def test_file_that_is_not_utf8_names_the_first_bad_byte(tmp_path: Path) -> None:
    kb = tmp_path / "latin1.lp"
    kb.write_bytes(b"item(a).\nitem(caf\xe9). % caf\xe9\n")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert info.value.first_line() == f"{kb}:2:9: error: invalid UTF-8 byte 0xe9"


def test_a_byte_order_mark_is_named(tmp_path: Path) -> None:
    # (before: "unexpected character (U+FEFF)" and a hint about quoted strings)
    kb = tmp_path / "bom.lp"
    kb.write_bytes(b"\xef\xbb\xbfitem(a).\n")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert info.value.first_line() == f"{kb}:1:1: error: the file starts with a UTF-8 byte-order mark (BOM)"
    assert "without a byte-order mark" in (info.value.hint or "")


def test_included_file_is_checked_too(tmp_path: Path) -> None:
    (tmp_path / "main.lp").write_text('#include "other.txt".\na.\n')
    (tmp_path / "other.txt").write_text("b(99999999999).\n")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([tmp_path / "main.lp"])
    assert info.value.first_line() == (
        f"{tmp_path / 'other.txt'}:1:3-14: error: integer 99999999999 is out of range"
    )


def test_big_integer_in_file_is_refused_not_wrapped(tmp_path: Path) -> None:
    kb = tmp_path / "big.lp"
    kb.write_text("x(99999999999).\n")
    with pytest.raises(KBSyntaxError) as info:
        AspProgram([kb])
    assert info.value.first_line() == f"{kb}:1:3-14: error: integer 99999999999 is out of range"
    assert '"99999999999"' in (info.value.hint or "")


def test_query_add_and_atoms_are_checked_and_program_stays_usable() -> None:
    program = AspProgram(program='item(coffee). label("café"). #external here(a).')
    with pytest.raises(KBSyntaxError) as info:
        program.query("?- item(café).")
    assert info.value.first_line() == "<query>:1:12-13: error: unexpected character 'é' (U+00E9)"
    with pytest.raises(KBSyntaxError, match="out of range"):
        program.query("X = 99999999999")
    with pytest.raises(KBSyntaxError) as info:
        program.add("fact(café).", label="<asserted>")
    assert info.value.first_line().startswith("<asserted>:1:9-10: error: unexpected character")
    with pytest.raises(KBSyntaxError, match="unexpected character 'é'"):
        parse_atom("here(é).")
    assert names(program.query("item(X)")) == ["coffee"]
    assert [b["X"].string for b in program.query("label(X)")] == ["café"]


def test_a_query_is_one_rule_body() -> None:
    # (before: `p(X). p(3)` added the fact p(3) to every later query, and
    # `p(X). :- p(1)` left the program without an answer set for good)
    program = AspProgram(program="p(1). p(2).")
    for text in ("p(X). p(3)", "p(X). :- p(1)"):
        with pytest.raises(KBSyntaxError) as info:
            program.query(text)
        assert info.value.first_line() == (
            "<query>:1:7: error: a query is one rule body: text after its `.`"
        )
    assert [str(b["X"]) for b in program.query("p(X)")] == ["1", "2"]
    assert program.query("p(X). % a comment. with periods") != []


def test_a_deeply_nested_query_term() -> None:
    # a term nested 1000 deep (a file reads it; the query's variable walk recursed)
    program = AspProgram(program="p(1).")
    deep = "f(" * 1000 + "X" + ")" * 1000
    assert program.query(f"p({deep})") == []
    assert program.query_variables(f"p({deep}), p(Y)") == ["X", "Y"]


def test_a_term_nested_deeper_than_clingo_survives_is_refused_at_its_place(
    tmp_path: Path,
) -> None:
    """QA 23: `p(f(f(...a...)))` nested 100,000 deep killed the process
    (SIGSEGV in clingo's grounder; `kbsdm query`, `check` and the REPL)."""
    from engine.asp import MAX_NESTING, check_text

    deep = "p(" + "f(" * MAX_NESTING + "a" + ")" * (MAX_NESTING + 1) + ".\n"
    path = tmp_path / "deep.lp"
    path.write_text("% a comment ((((\nq.\n" + deep)
    with pytest.raises(KBSyntaxError) as err:
        AspProgram([path])
    # the (MAX_NESTING + 1)-th parenthesis opens at character 2 * (MAX_NESTING + 1)
    assert err.value.first_line() == (
        f"{path}:3:{2 * (MAX_NESTING + 1)}-{2 * (MAX_NESTING + 1) + 1}: error: "
        f"parentheses nested more than {MAX_NESTING} levels deep")
    # as deep as allowed, or as many parentheses one after another, is read
    ok = "p(" + "f(" * (MAX_NESTING - 1) + "a" + ")" * MAX_NESTING + ".\n"
    assert check_text(ok, "ok.lp") == []
    assert check_text("q(1). " * (MAX_NESTING + 5), "flat.lp") == []
    # parentheses in strings and comments do not count
    assert check_text('s("' + "(" * (MAX_NESTING + 1) + '"). % ' + "(" * 20_001, "s.lp") == []
