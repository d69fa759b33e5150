"""Every problem of a P-log program, not only the first: what ``kbsdm check`` lists.

(Before, the P-log checks raised at the first problem, so ``kbsdm check`` reported
one of several independent mistakes.)  The expected lists are read off the
programs by hand: each named row or statement is wrong on its own.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from engine.cli import main
from engine.errors import EngineError, KnowledgeError
from engine.plog import all_problems, check_plog, load_plog, parse_plog

ROOT = Path(__file__).resolve().parents[2]


def _firsts(text: str) -> list[str]:
    with pytest.raises(EngineError) as info:
        parse_plog(text, "x.plog")
    return [e.first_line() for e in all_problems(info.value)]


def test_sums_of_different_rows_and_attributes_are_all_reported() -> None:
    text = (
        "p = {s, v}. t = {m, a, e}. b = {y, n}.\n"
        "who : p. time : t. int : b.\n"
        "random(who). [rt] random(time). [ri] random(int).\n"
        "[rt] pr(time = m | who = s) = 95/100.\n"
        "[rt] pr(time = a | who = s) = 15/100.\n"
        "[rt] pr(time = m | who = v) = 6/10.\n"
        "[rt] pr(time = a | who = v) = 6/10.\n"
        "[ri] pr(int = y | who = s) = 3/10.\n"
        "[ri] pr(int = n | who = s) = 8/10.\n"
    )
    # who=s: 95/100 + 15/100 = 11/10; who=v: 6/10 + 6/10 = 6/5; int, who=s: 11/10
    assert _firsts(text) == [
        "x.plog:5:1-38: error: probabilities of `time` sum to 11/10 (above 1) when who=s",
        "x.plog:7:1-36: error: probabilities of `time` sum to 6/5 (above 1) when who=v",
        "x.plog:9:1-35: error: probabilities of `int` sum to 11/10 (above 1) when who=s",
    ]


def test_the_raised_error_renders_every_problem() -> None:
    text = "s = {a, b}. x : s. y : s.\nrandom(x). random(y).\npr(x=a) = 0.7. pr(x=b) = 0.7.\npr(y=a) = 0.6. pr(y=b) = 0.6.\n"
    with pytest.raises(KnowledgeError) as info:
        parse_plog(text, "x.plog")
    rendered = info.value.render()
    assert "probabilities of `x` sum to 7/5" in rendered
    assert "probabilities of `y` sum to 6/5" in rendered
    assert len(all_problems(info.value)) == 2


def test_independent_statement_problems_are_all_reported() -> None:
    text = (
        "s = {a, b}. x : s. y : s.\n"
        "random(x).\n"
        "p :- x = c.\n"                 # unknown value
        "pr(y = a) = 1/2.\n"            # no random selection rule for y
        "q :- z = a.\n"                 # unknown attribute
    )
    assert _firsts(text) == [
        "x.plog:3:10: error: unknown value `c` of attribute `x`",
        "x.plog:4:1-17: error: pr-atom for `y`, which has no random selection rule",
        "x.plog:5:6: error: unknown attribute `z`",
    ]
    # a random rule that cannot be ground does not orphan its pr-atoms
    assert _firsts("s = {a}. x : s.\nrandom(x) :- zz = a.\npr(x = a) = 1.\n") == [
        "x.plog:2:14: error: unknown attribute `zz`",
    ]


def test_an_overlap_found_in_many_contexts_is_one_problem() -> None:
    text = (
        "s = {a, b}. t = {u, v}. x : s. w : t. k : t.\n"
        "random(w). random(k). random(x).\n"
        "pr(x = a | w = u) = 1/4.\n"
        "pr(x = a | k = u) = 1/2.\n"
    )
    # both apply when w=u, k=u: one problem, whatever else the context holds
    assert _firsts(text) == [
        "x.plog:4:1-25: error: two pr-atoms for `x=a` can apply together",
    ]


def test_syntax_errors_of_different_files_are_all_reported(tmp_path: Path) -> None:
    (tmp_path / "a.plog").write_text("s = {a, b}\nx : s.\n")
    (tmp_path / "b.plog").write_text("t = {1..0}.\n")
    problems = check_plog([tmp_path / "a.plog", tmp_path / "b.plog"])
    assert [p.first_line() for p in problems] == [
        f"{tmp_path / 'a.plog'}:1:11: error: missing `.` at end of statement",
        f"{tmp_path / 'b.plog'}:1:6-10: error: the range `1..0` in sort `t` is empty",
    ]
    assert check_plog([ROOT / "kb/intention/context.plog"]) == []
    with pytest.raises(EngineError):
        load_plog([tmp_path / "a.plog", tmp_path / "b.plog"])


def _broken_intention(tmp_path: Path) -> Path:
    """kb/intention with two rows past 1 (the QA report's reproduction)."""
    kb = tmp_path / "intention"
    shutil.copytree(ROOT / "kb/intention", kb)
    ctx = kb / "context.plog"
    text = ctx.read_text()
    old = "[rt] pr(time = morning   | identity = student)   = 15/100."
    assert old in text
    text = text.replace(old, "[rt] pr(time = morning   | identity = student)   = 95/100.")
    text += "\n[rd] pr(intention = not_interested | identity = student) = 8/10.\n"
    ctx.write_text(text)
    return kb


def test_kbsdm_check_lists_every_plog_problem(tmp_path: Path, capsys) -> None:
    kb = _broken_intention(tmp_path)
    assert main(["check", str(kb)]) == 1
    err = capsys.readouterr().err
    # student: time 95/100 + 15/100 = 11/10; intention 3/10 + 8/10 = 11/10
    assert "probabilities of `time` sum to 11/10 (above 1) when identity=student" in err
    assert "probabilities of `intention` sum to 11/10 (above 1) when identity=student" in err
    assert err.rstrip().endswith(": 2 problems")
    assert main(["check", str(kb), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert [p["message"] for p in report["problems"]] == [
        "probabilities of `time` sum to 11/10 (above 1) when identity=student",
        "probabilities of `intention` sum to 11/10 (above 1) when identity=student",
    ]
    # the Python API lists the same two (the CLI and check_kb agree)
    from engine.compile import check_kb

    assert [p.message for p in check_kb(kb)] == [p["message"] for p in report["problems"]]


def test_each_dependency_cycle_is_one_problem_and_declarations_stop_the_checks() -> None:
    text = (
        "s = {a, b}. x : s. y : s. u : s. v : s.\n"
        "[rx] random(x). [ry] random(y). [ru] random(u). [rv] random(v).\n"
        "[rx] pr(x = a | y = a) = 1/2.\n"
        "[ry] pr(y = a | x = a) = 1/2.\n"
        "[ru] pr(u = a | v = a) = 1/2.\n"
        "[rv] pr(v = a | u = a) = 1/2.\n"
    )
    assert _firsts(text) == [
        "x.plog:3:1-30: error: random attributes `x` and `y` depend on each other in a cycle",
        "x.plog:5:1-30: error: random attributes `u` and `v` depend on each other in a cycle",
    ]
    # an undeclared sort: its attribute's uses would all be "unknown", so only it is listed
    assert _firsts("s = {a}. x : t.\nrandom(x). pr(x = a) = 2/3. pr(x = a) = 1/3.\n") == [
        "x.plog:1:14: error: unknown sort `t` in declaration of attribute `x`",
    ]


def test_kbsdm_check_reads_the_plog_files_of_a_model_without_a_plog_prior(
    tmp_path: Path, capsys
) -> None:
    # (before: only `initial(plog)` made check read them; `kbsdm query` reads them always)
    kb = tmp_path / "tiger"
    shutil.copytree(ROOT / "kb/tiger", kb)
    (kb / "extra.plog").write_text("s = {a, b}. x : s. random(x).\npr(x=a) = 0.7. pr(x=b) = 0.7.\n")
    assert main(["check", str(kb)]) == 1
    err = capsys.readouterr().err
    assert f"{kb / 'extra.plog'}:2:16-30: error: probabilities of `x` sum to 7/5 (above 1)" in err
    assert err.rstrip().endswith(": 1 problem")
    (kb / "extra.plog").write_text("s = {a, b}. x : s. random(x).\n")
    assert main(["check", str(kb)]) == 0


def test_name_errors_and_sum_errors_are_reported_together() -> None:
    text = (
        "s = {a, b}. x : s. y : s.\n"
        "random(x). random(y).\n"
        "p :- x = c.\n"                          # unknown value
        "pr(y = a) = 0.7. pr(y = b) = 0.7.\n"    # 7/5
        "pr(x = c) = 0.9. pr(x = a) = 0.2.\n"    # unknown value: left out of x's table
    )
    assert _firsts(text) == [
        "x.plog:3:10: error: unknown value `c` of attribute `x`",
        "x.plog:4:18-34: error: probabilities of `y` sum to 7/5 (above 1)",
        "x.plog:5:8: error: unknown value `c` of attribute `x`",
    ]


def test_programs_every_query_refuses_are_problems_of_check(tmp_path: Path) -> None:
    # (QA 20: `kbsdm check` said "ok" of these, and every query then failed)
    head = "c = {a, b}. x : c. [r] random(x).\n"
    cases = {
        "p :- not q.\nq :- not p.\nx = a :- p.\n":
            "n.plog:2:1-12: error: the rules form a cycle through `not`: p -> q -> p",
        ":- x = a.\n:- x = b.\n":
            "n.plog:2:1-10: error: the program has no possible world: its constraints rule "
            "out every world",
        "obs(x = a).\nobs(x = b).\n":
            "n.plog:2:1-11: error: the program has no possible world: its constraints and "
            "observations rule out every world",
    }
    path = tmp_path / "n.plog"
    for body, expected in cases.items():
        path.write_text(head + body)
        problems = check_plog([path])
        assert [p.first_line() for p in problems] == [f"{tmp_path}/{expected}"], body
    # a cycle through `not` that nothing depends on is refused as well (P-log's
    # answer sets would split the worlds; ProbLog dropped the rules)
    path.write_text(head + "p :- not q.\nq :- not p.\n")
    assert [p.first_line() for p in check_plog([path])] == [
        f"{tmp_path}/n.plog:2:1-12: error: the rules form a cycle through `not`: p -> q -> p"]


def test_a_huge_range_is_refused_at_the_declaration_and_a_large_one_is_quick() -> None:
    # (QA 20: `{1..100000000}` hung the parser, building the list first, and the
    # duplicate check was quadratic: 20000 unused values took 5.8 s)
    from engine.plog.syntax import MAX_SORT_VALUES

    assert MAX_SORT_VALUES == 100_000  # (the message below spells it)
    assert _firsts("big = {0..100000}.\n") == [
        "x.plog:1:8-17: error: sort `big` has more than 100000 values (the range `0..100000`)"]
    p = parse_plog("big = {1..100000}. c = {a, b}. x : c. random(x).")
    assert len(p.sorts["big"]) == MAX_SORT_VALUES
    assert _firsts("s = {a, b, 1..3, a}.") == ["x.plog:1:1: error: sort `s` lists `a` twice"]
