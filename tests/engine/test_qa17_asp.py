"""QA 17 findings on ASP queries (engine.asp, kbsdm query): optimization
statements (finding 5), answers that say how they were read with several
answer sets (4), queries that do not accumulate (13).

The expected answers are derived by hand in the comments, from the
definition of an (optimal) answer set: each program is small enough to list
its answer sets and their costs.
"""

from __future__ import annotations

from pathlib import Path

import clingo
import pytest

from engine.asp import AspProgram
from engine.cli import main


def names(bindings: list[dict[str, clingo.Symbol]], var: str = "X") -> list[str]:
    return [str(b[var]) for b in bindings]


# ------------------------------------------------- finding 5: optimization
# The QA's opt/a.lp: answer sets {p(1)}, {p(2)}, {p(3)} with costs 1, 2, 3;
# the only optimal one is {p(1)}.  kbsdm answered `no` (cautious) and
# `1, 2, 3` (brave): the consequences of the models met while optimizing.
MINIMIZE = "1 { p(1..3) } 1. #minimize { X : p(X) }."

# Answer sets: the subsets of {a, b, c} with a or b.  Costs: {a} 1, {b} 1,
# {a,b} 2, {a,c} 3, {b,c} 3, {a,b,c} 4.  Optimal: {a} and {b} (cost 1), so a
# and b are brave, not cautious; c is in no optimal one (cautious `not c`).
# (Each weak constraint has its own term tuple: clingo sums a set of tuples,
# so `:~ a. [1]` and `:~ b. [1]` would cost {a,b} 1, not 2.)
WEAK = "{ a; b; c }. :- not a, not b. :~ a. [1,a] :~ b. [1,b] :~ c. [2,c]"

# Level 2 (first) penalises p(1) and p(2); level 1 costs X: p(3) (0, 3) beats
# p(4) (0, 4), p(1) (1, 1) and p(2) (1, 2).
LEXICOGRAPHIC = "1 { p(1..4) } 1. #minimize { 1@2,X : p(X), X <= 2 }. #minimize { X@1 : p(X) }."

# #maximize: p(3) has the largest sum.
MAXIMIZE = "1 { p(1..3) } 1. #maximize { X : p(X) }."


@pytest.mark.parametrize("mode", ["cautious", "brave"])
def test_minimize_consequences_are_those_of_the_optimal_answer_set(mode: str) -> None:
    program = AspProgram(program=MINIMIZE)
    assert names(program.query("p(X)", mode=mode)) == ["1"]
    assert program.query("p(2)", mode=mode) == []
    assert program.query("not p(2), not p(3)", mode=mode) == [{}]


def test_weak_constraints_two_optimal_answer_sets() -> None:
    program = AspProgram(program=WEAK)
    assert program.query("a", mode="cautious") == []
    assert program.query("a", mode="brave") == [{}]
    assert program.query("b", mode="brave") == [{}]
    assert program.query("c", mode="brave") == []
    assert program.query("not c", mode="cautious") == [{}]
    # {a, b} (cost 2) is an answer set but not an optimal one
    assert program.query("a, b", mode="brave") == []
    assert {str(s) for s in program.brave()} == {"a", "b"}
    assert program.cautious() == frozenset()


def test_answer_sets_are_the_optimal_ones() -> None:
    program = AspProgram(program=WEAK)
    assert sorted(sorted(map(str, m)) for m in program.answer_sets()) == [["a"], ["b"]]
    assert len(program.answer_sets(limit=1)) == 1


@pytest.mark.parametrize("text", [LEXICOGRAPHIC, MAXIMIZE])
def test_priorities_and_maximize(text: str) -> None:
    program = AspProgram(program=text)
    assert names(program.query("p(X)")) == ["3"]
    assert names(program.query("p(X)", mode="brave")) == ["3"]


def test_without_optimization_every_answer_set_counts() -> None:
    # (unchanged: three answer sets, one pick each)
    program = AspProgram(program="item(coffee; tea; water). { pick(X) : item(X) } = 1.")
    assert program.query("pick(X)") == []
    assert names(program.query("pick(X)", mode="brave")) == ["coffee", "tea", "water"]
    assert len(program.answer_sets()) == 3


def test_cli_query_with_minimize(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "a.lp").write_text(MINIMIZE + "\n")
    assert main(["query", str(tmp_path), "p(X)"]) == 0
    assert capsys.readouterr().out.split("\n")[:3] == ["X", "-", "1"]
    assert main(["query", str(tmp_path), "--mode", "brave", "p(X)"]) == 0
    assert capsys.readouterr().out.split("\n")[:3] == ["X", "-", "1"]


# ------------------------------------------- finding 13: no accumulation
ITEMS = "item(coffee; tea; water). #external here(X) : item(X). at(X) :- here(X).\n"


def test_many_queries_do_not_accumulate_and_answer_the_same() -> None:
    # The QA's batch pattern: `item(X), X != v` is every item but v.
    program = AspProgram(program=ITEMS)
    items = ["coffee", "tea", "water"]
    for i in range(400):
        v = items[i % 3]
        assert names(program.query(f"item(X), X != {v}")) == [x for x in items if x != v]
    # the control was built again without the queries (their statements were
    # all kept before, 2 a query, and every grounding went over them)
    assert program.rebuilds >= 1
    assert program._query_statements < 2 * 400
    private = [a.symbol for a in program.control.symbolic_atoms
               if a.symbol.name.startswith("__kbsdm_q")]
    assert len(private) < 3 * 400


def test_rebuild_keeps_externals_text_and_parameters(tmp_path: Path) -> None:
    path = tmp_path / "a.lp"
    path.write_text(
        ITEMS + "#external param(size, S) : S = 1..3.\nbig :- param(size, 3).\n"
    )
    program = AspProgram([path], parameters={"size": ["3"]})
    program.add("extra(1).", name="more", label="<more>")
    program.ground([("base", ()), ("more", ())])
    program.assign_external("here(coffee)", True)
    program.assign_external("here(tea)", None)  # free: brave, not cautious
    program.release_external("here(water)")

    def answers() -> list[object]:
        return [
            names(program.query("at(X)")),
            names(program.query("at(X)", mode="brave")),
            program.query("big"),
            program.query("extra(1)"),
            program.is_external("here(water)"),
        ]

    expected = [["coffee"], ["coffee", "tea"], [{}], [{}], False]
    assert answers() == expected
    path.write_text("item(other).\n")  # the replay does not read the file again
    program._rebuild()
    assert program.rebuilds == 1
    assert answers() == expected
    assert [str(s) for s in program.facts("item", 1)] == ["item(coffee)", "item(tea)", "item(water)"]
    program.assign_external("here(tea)", False)  # the new control is the one used
    assert names(program.query("at(X)", mode="brave")) == ["coffee"]
