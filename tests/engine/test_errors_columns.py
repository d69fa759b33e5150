"""Columns of clingo's diagnostics count characters, as editors and kbsdm's own
checks do; an unsafe rule is shown as written (QA 23).

clingo counts UTF-8 bytes: on a line with ``"ééé"`` before the error its
column was three too far.  The expected columns below are ``str.index`` of
the offending text in the line (1-based), an independent count.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from engine.asp import AspProgram
from engine.compile import compile_kb
from engine.errors import KBGroundingError, KBSyntaxError, Note, SourceSpan


def _col(line: str, text: str) -> int:
    return line.index(text) + 1


def test_in_characters_counts_characters_not_bytes() -> None:
    line = 'label(a, "ééé"). x(1 2).'
    byte_col = len(line[: line.index("2")].encode()) + 1  # clingo's column
    span = SourceSpan("a.lp", 1, byte_col, None, byte_col + 1)
    assert byte_col == _col(line, "2") + 3
    assert span.in_characters([line]) == SourceSpan("a.lp", 1, _col(line, "2"), None,
                                                    _col(line, "2") + 1)
    # a byte inside a two-byte character is that character (inclusive ends)
    first = _col(line, "é")  # its bytes are columns first and first + 1
    assert SourceSpan("a.lp", 1, first + 1).in_characters([line]).column == first
    assert SourceSpan("a.lp", 1, first + 2).in_characters([line]).column == first + 1
    assert span.in_characters(None) is span
    assert Note("n", span).in_characters([line]).span == span.in_characters([line])
    ascii_span = SourceSpan("a.lp", 2, 5)
    assert ascii_span.in_characters([line, "p(1 2)."]) is ascii_span


def test_a_syntax_error_after_non_ascii_text_points_at_the_character(tmp_path: Path) -> None:
    line = 'label(a, "ééé"). x(1 2).'
    (tmp_path / "a.lp").write_text(line + "\n", encoding="utf-8")
    with pytest.raises(KBSyntaxError) as err:
        AspProgram([tmp_path / "a.lp"])
    assert (err.value.span.line, err.value.span.column) == (1, _col(line, "2"))


def test_an_unsafe_rule_is_shown_as_written_with_character_columns(tmp_path: Path) -> None:
    line = 'l(a, "ééé"). p(X) :- not q(X).'
    (tmp_path / "a.lp").write_text(line + "\n", encoding="utf-8")
    with pytest.raises(KBGroundingError) as err:
        AspProgram([tmp_path / "a.lp"]).ground()
    e = err.value
    assert list(e.details) == ["p(X) :- not q(X)."]
    assert e.span.column == _col(line, "p(X)")
    assert e.notes[0].span.column == _col(line, "X)")


MODEL = """\
factor(pos). value(pos, 1..2).
action(stay).
observation(none).
observes(stay, none).
pr_obs(stay, none, "1").
discount("0.9").
initial(pos, 1, "1").
% "é" before the rule: its columns must count characters
reward(stay, X) :- holds(pos, 1). % ééé
"""


def test_an_unsafe_model_rule_hides_the_source_tag(tmp_path: Path) -> None:
    (tmp_path / "model.lp").write_text(MODEL, encoding="utf-8")
    with pytest.raises(KBGroundingError) as err:
        compile_kb(tmp_path)
    e = err.value
    assert e.message.startswith("unsafe variables")
    # kbsdm's rewrite (an extra `__kbsdm_src(N)` body literal) was shown before
    assert list(e.details) == ["reward(stay, X) :- holds(pos, 1)."]
    assert not any("__kbsdm" in d for d in e.details)
    assert e.span.line == 9 and e.notes[0].span.column == _col(MODEL.splitlines()[8], "X)")
