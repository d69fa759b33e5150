"""Hints for a run-time parameter set to a value the knowledge base does not declare."""

from __future__ import annotations

import clingo

from engine.parameters import LISTED_VALUES, describe_values, parameter_problems


def _params(name: str, values: list[str]) -> list[clingo.Symbol]:
    return [clingo.Function("param", [clingo.Function(name), clingo.parse_term(v)])
            for v in values]


def test_integer_values_are_described_as_runs() -> None:
    # (report_stake declares 1..1000: its hint listed every number on one line)
    nums = [clingo.Number(n) for n in [*range(1, 1001), 2000, 2001, 3000]]
    assert describe_values(nums) == "1..1000, 2000, 2001, 3000"


def test_names_are_listed_up_to_a_limit() -> None:
    names = [clingo.Function(f"v{i}") for i in range(LISTED_VALUES + 5)]
    text = describe_values(names)
    assert text.startswith("v0, v1, ") and text.endswith("... (5 more)")
    assert describe_values(names[:3]) == "v0, v1, v2"


def test_a_number_gets_the_range_not_a_spelling_hint() -> None:
    # `0` was answered "Did you mean `90`?" (string similarity on numbers)
    declared = _params("report_stake", [str(n) for n in range(1, 1001)])
    [problem] = parameter_problems(declared, _params("report_stake", ["0"]))
    assert "cannot be `0`" in str(problem)
    assert problem.hint == "declared values: 1..1000"


def test_a_misspelt_name_still_gets_the_spelling_hint() -> None:
    declared = _params("track", ["knowledge", "dialog"])
    [problem] = parameter_problems(declared, _params("track", ["knowlege"]))
    assert "knowledge" in (problem.hint or "")


def test_mixed_numbers_and_names_hint_by_the_given_value() -> None:
    # (review: with 1..1000 and `off` declared, `0` got "Did you mean 90?" again)
    declared = _params("p", [*(str(n) for n in range(1, 1001)), "off"])
    [number] = parameter_problems(declared, _params("p", ["0"]))
    assert number.hint == "declared values: 1..1000, off"
    [name] = parameter_problems(declared, _params("p", ["of"]))
    assert "off" in (name.hint or "") and "90" not in (name.hint or "")
