"""Parsing P-log 1.0 text: the constructs existing programs use, and the errors."""

from __future__ import annotations

from fractions import Fraction

import pytest

from engine.errors import EngineError, KBGroundingError, KBSyntaxError, KnowledgeError
from engine.plog import load_plog, parse_plog, parse_query
from engine.plog.translate import to_problog

# The shape of LCORPP's reason0.plog (branch aaai): irregular spacing, a
# space before the period, labels shared by random rules and pr-atoms,
# commented-out #domain lines.
ORIGINAL_STYLE = """\
time = {morning, afternoon, evening}.
location={library,classroom}.
person = {student, professor, visitor}.

atlocation :location.
currenttime : time.
identity: person.

%#domain person(P).
[rl] random(atlocation).
[rt] random(currenttime).
[ri] random(identity).

[rt] pr(currenttime = morning | identity = student) = 15/100.
[rl] pr(atlocation = library | identity = visitor) =7/10 .
?{currenttime=morning}|obs(atlocation = library).
"""


def test_original_style_program_parses() -> None:
    p = parse_plog(ORIGINAL_STYLE, "r.plog")
    assert p.sorts["location"] == ("library", "classroom")
    assert dict(p.attributes) == {
        "atlocation": "location",
        "currenttime": "time",
        "identity": "person",
    }
    assert [x.prob for x in p.pr_atoms] == [Fraction(3, 20), Fraction(7, 10)]
    (q,) = p.queries
    assert q.target == (("currenttime", "morning"),)
    assert q.observed == (("atlocation", "library"),)
    assert q.text == "?{currenttime=morning}|obs(atlocation = library)."


def test_decimal_integer_and_range_forms() -> None:
    p = parse_plog("n = {1..3, x}. a : n. random(a). pr(a=1) = 0.25. pr(a=x) = 0.")
    assert p.sorts["n"] == ("1", "2", "3", "x")
    assert parse_plog("n = {4..4}. a : n. random(a).").sorts["n"] == ("4",)
    assert [x.prob for x in p.pr_atoms] == [Fraction(1, 4), Fraction(0)]


@pytest.mark.parametrize(
    ("text", "target", "observed", "do"),
    [
        (
            "P(intention=interested | currenttime=afternoon, atlocation=library)",
            (("intention", "interested"),),
            (("currenttime", "afternoon"), ("atlocation", "library")),
            (),
        ),
        (
            "?{intention=interested} | obs(currenttime=morning), do(x=y).",
            (("intention", "interested"),),
            (("currenttime", "morning"),),
            (("x", "y"),),
        ),
        ("?{a=b, c=d}", (("a", "b"), ("c", "d")), (), ()),
        ("P(a=b | do(c=d), e=f)", (("a", "b"),), (("e", "f"),), (("c", "d"),)),
    ],
)
def test_parse_query_forms(text, target, observed, do) -> None:
    q = parse_query(text)
    assert (q.target, q.observed, q.do) == (target, observed, do)


def test_parse_query_syntax_error() -> None:
    with pytest.raises(KBSyntaxError) as info:
        parse_query("P(a=b | c)")
    assert info.value.first_line() == "<query>:1:10: error: expected `=` or `!=`, found `)`"


@pytest.mark.parametrize(
    ("text", "first_line"),
    [
        # code loading and Prolog directives are refused by the grammar
        ("#script (python)\nimport os\n#end.", "x.plog:1:1: error: `#script` is not P-log: programs cannot load code or directives"),
        ("#include \"a.lp\".", "x.plog:1:1: error: `#include` is not P-log: programs cannot load code or directives"),
        (":- use_module(library(lists)).", "x.plog:1:22: error: expected `)` or `,`, found `(`"),
        (":- load_external('x.py').", "x.plog:1:18: error: unexpected character `'`"),
        ("a(X) :- b(X).", "x.plog:1:1: error: cannot infer the sort of variable `X`: use it as an argument or value of an attribute in the same statement, or declare `#domain <sort>(X).`"),
        ("s = {a}. x : s. ?{x=X}.", "x.plog:1:21: error: expected a value, found variable `X` (variables may appear only in rules)"),
        ("s = {a}. x : s -> s. random(x).", "x.plog:1:29: error: attribute `x` takes 1 argument(s), given 0"),
        ("s = {a, b}\nx : s.", "x.plog:1:11: error: missing `.` at end of statement"),
        ("s = {a, b}. x : s. random(x). pr(x=a) = 2.", "x.plog:1:41: error: probability 2 is above 1"),
        ("s = {a, b}. x : s. random(x). pr(x=a) = 1/0.", "x.plog:1:41: error: probability has a zero denominator"),
        ("s = {a}. x : t.", "x.plog:1:14: error: unknown sort `t` in declaration of attribute `x`"),
        # (an empty range crashed later: IndexError in the pr-atom checks)
        ("s = {3..1}.\nx : s.\n[r] random(x).", "x.plog:1:6-10: error: the range `3..1` in sort `s` is empty"),
        ("s = {a, 5..4}. x : s. random(x).", "x.plog:1:9-13: error: the range `5..4` in sort `s` is empty"),
        ("s = {a}. x : s. pr(x=a) = 1.", "x.plog:1:17-29: error: pr-atom for `x`, which has no random selection rule"),
        ("s = {a}. x : s. random(y).", "x.plog:1:24: error: unknown attribute `y`"),
        ("s = {a}. x : s. random(x). y = a.", "x.plog:1:28: error: unknown attribute `y`"),
        ("s = {abcd}. x : s. random(x). p :- x = abce.", "x.plog:1:40: error: unknown value `abce` of attribute `x`. Did you mean `abcd`?"),
        ("s = {a}. x : s. [r] random(x). [q] pr(x=a) = 1.", "x.plog:1:32-48: error: pr-atom label `q` does not match the random selection rule `[r] random(x)`"),
    ],
)
def test_errors_first_line(text: str, first_line: str) -> None:
    with pytest.raises(EngineError) as info:
        parse_plog(text, "x.plog")
    assert info.value.first_line() == first_line


def test_control_character_is_named_by_code() -> None:
    """Reference (QA 16c, #5): a raw NUL was printed into the message."""
    with pytest.raises(KBSyntaxError) as info:
        parse_plog("s = {a, b}.\nx : s.\x00\n", "x.plog")
    # line 2 `x : s.` is 6 characters, so the NUL is at column 7
    assert info.value.first_line() == "x.plog:2:7: error: unexpected character U+0000"


@pytest.mark.parametrize(
    ("number", "end", "hint"),
    [("1e-3", 21, "write `0.001` or `1/1000`"), ("2.5E-1", 23, "write `0.25` or `1/4`")],
)
def test_exponent_in_a_probability_is_explained(number: str, end: int, hint: str) -> None:
    """Reference (QA 16c, #9): `pr(x = a) = 1e-3.` said "unexpected character
    `-`"; the number is named, with its decimal and fraction spellings."""
    text = f"s = {{a, b}}.\nx : s.\n[r] random(x).\n[r] pr(x = a) = {number}.\n"
    with pytest.raises(KBSyntaxError) as info:
        parse_plog(text, "x.plog")
    # the number starts at column 17 of line 4 (`[r] pr(x = a) = ` is 16 characters)
    assert info.value.first_line() == (
        f"x.plog:4:17-{end}: error: `{number}`: exponents are not supported in P-log numbers"
    )
    assert info.value.details == (
        "probabilities are written as decimals (`0.25`) or fractions (`1/4`)",
    )
    assert info.value.hint == hint


def test_a_huge_exponent_is_named_without_spelling_it_out() -> None:
    """Reference (review 16k, #1): `1e-5000` raised Python's ValueError (more
    than 4300 digits to print) and `1e-9999999` took 9 s first; the number is
    named as for small exponents, with no decimal to write instead."""
    for number in ("1e-5000", "1e-9999999", "1e400"):
        text = f"s = {{a, b}}.\nx : s.\n[r] random(x).\n[r] pr(x = a) = {number}.\n"
        with pytest.raises(KBSyntaxError) as info:
            parse_plog(text, "x.plog")
        assert info.value.first_line().endswith(
            f"error: `{number}`: exponents are not supported in P-log numbers")
        assert info.value.hint is None


def test_error_classes() -> None:
    with pytest.raises(KBSyntaxError):
        parse_plog("s = {a} x : s.")
    with pytest.raises(KBGroundingError):
        parse_plog("x : nosort.")
    with pytest.raises(KnowledgeError):
        parse_plog("s = {a, b}. x : s. random(x). pr(x=a) = 0.7. pr(x=b) = 0.7.")


def test_sum_above_one_names_every_rule() -> None:
    text = "s = {a, b, c}.\nx : s.\nrandom(x).\npr(x=a) = 0.7.\npr(x=b) = 1/2.\n"
    with pytest.raises(KnowledgeError) as info:
        parse_plog(text, "x.plog")
    assert info.value.render().splitlines() == [
        "x.plog:5:1-15: error: probabilities of `x` sum to 6/5 (above 1)",
        "x.plog:4:1-15: note: pr(x=a) = 0.7",
        "x.plog:5:1-15: note: pr(x=b) = 1/2",
    ]


def test_overlap_names_both_rules() -> None:
    text = "s = {a, b}.\nx : s.\ny : s.\nrandom(x). random(y).\npr(x=a | y=a) = 1/2.\npr(x=a) = 1/3.\n"
    with pytest.raises(KnowledgeError) as info:
        parse_plog(text, "x.plog")
    lines = info.value.render().splitlines()
    assert lines[0] == "x.plog:6:1-15: error: two pr-atoms for `x=a` can apply together"
    assert lines[1] == "  both apply when y=a"
    assert lines[2] == "x.plog:5:1-21: note: pr(x=a | y=a) = 1/2"
    assert lines[3] == "x.plog:6:1-15: note: pr(x=a) = 1/3"


def test_exclusive_bodies_are_not_an_overlap() -> None:
    parse_plog("s = {a, b}. x : s. y : s. random(x). random(y). pr(x=a | y=a) = 1. pr(x=a | y=b) = 0.")


def test_several_files_form_one_program(tmp_path) -> None:
    (tmp_path / "decl.plog").write_text("s = {a, b}.\nx : s.\n[r] random(x).\n")
    (tmp_path / "rows.plog").write_text("[r] pr(x=a) = 1/4.\n")
    p = load_plog([tmp_path / "decl.plog", tmp_path / "rows.plog"])
    assert p.tables["x"].rows[0].probs == (("a", Fraction(1, 4)), ("b", Fraction(3, 4)))
    with pytest.raises(KnowledgeError) as info:
        load_plog([tmp_path / "decl.plog", tmp_path / "rows.plog", tmp_path / "rows.plog"])
    assert "two pr-atoms for `x=a`" in info.value.first_line()


def test_generated_problog_has_no_user_directive() -> None:
    # a user predicate named like a Prolog directive is just a prefixed atom
    p = parse_plog("s = {a}. x : s. random(x). :- use_module(lists). consult :- x = a.")
    text = to_problog(p)
    assert not any(line.lstrip().startswith(":-") for line in text.splitlines())
    assert "up_use_module(lists)" in text and "use_module(lists)" not in text.replace("up_use_module", "")


def test_parameters_and_variables_are_ground() -> None:
    p = parse_plog(
        "rooms = {r1, r2}. yn = {yes, no}.\n"
        "light : rooms -> yn.\n"
        "[l] random(light(R)).\n"
        "[l] pr(light(R) = yes) = 1/4.\n"
        "dark(R) :- light(R) = no.\n"
    )
    assert dict(p.attributes) == {"light(r1)": "yn", "light(r2)": "yn"}
    assert sorted(p.random_rules) == ["light(r1)", "light(r2)"]
    assert [x.attr for x in p.pr_atoms] == ["light(r1)", "light(r2)"]
    assert [str(r.head) for r in p.rules] == ["dark(r1)", "dark(r2)"]
    text = to_problog(p)
    assert "1/4::av_light(r1, yes); 3/4::av_light(r1, no)." in text
    assert "up_dark(r2) :- av_light(r2, no)." in text


def test_domain_declarations_give_variable_sorts() -> None:
    # P-log 1.0 `#domain` (LCORPP's reason0.plog has them commented out)
    p = parse_plog(
        "person = {ann, bob}. yn = {yes, no}.\n"
        "#domain person(P).\n"
        "busy : yn. random(busy).\n"
        "works(P) :- busy = yes.\n"
    )
    assert [str(r.head) for r in p.rules] == ["works(ann)", "works(bob)"]
    with pytest.raises(KBGroundingError) as info:
        parse_plog("#domain persn(P).\nperson = {a}.", "x.plog")
    assert info.value.first_line() == (
        "x.plog:1:9: error: unknown sort `persn` in `#domain`. Did you mean `person`?"
    )


def test_plog_file_not_utf8_is_located(tmp_path) -> None:
    """Reference (QA D6): load_plog raised UnicodeDecodeError on a Latin-1 file."""
    path = tmp_path / "lat.plog"
    path.write_bytes(b"s = {a, b}.\nx : s. % caf\xe9\n")
    with pytest.raises(KBSyntaxError) as info:
        load_plog([path])
    assert info.value.first_line() == f"{path}:2:13: error: invalid UTF-8 byte 0xe9"


# Reference (QA D8): under P-log's semantics the program below gives every
# world weight 1/4, so P(x=a) = 1/2; kbsdm's ProbLog translation derives each
# random attribute from its parents and returned 0 for every value.  Such
# cycles are refused at load time, naming the attributes and rules.
CYCLIC = """\
s = {a, b}.
x : s.
y : s.
[r] random(x).
[q] random(y).
[r] pr(x=a | y=a) = 1/2.
[q] pr(y=a | x=a) = 1/2.
"""


def test_cyclic_random_attributes_are_refused() -> None:
    with pytest.raises(KnowledgeError) as info:
        parse_plog(CYCLIC, "c.plog")
    err = info.value
    assert err.first_line() == (
        "c.plog:6:1-25: error: random attributes `x` and `y` depend on each other in a cycle"
    )
    assert err.details == ("dependencies: x -> y -> x",)
    assert [n.render() for n in err.notes] == [
        "c.plog:6:1-25: note: `x` depends on `y` here",
        "c.plog:7:1-25: note: `y` depends on `x` here",
    ]
    assert "acyclic" in (err.hint or "")


@pytest.mark.parametrize(
    ("extra", "first_line"),
    [
        ("[r] pr(x=a | x=b) = 1/2.\n", "c.plog:4:1-25: error: random attribute `x` depends on itself"),
        (
            "[r] pr(x=a | p) = 1/2.\np :- y = a.\n[q] random(y) :- x = b.\n",
            "c.plog:4:1-23: error: random attributes `x` and `y` depend on each other in a cycle",
        ),
    ],
    ids=["self", "through-rule-and-random-rule"],
)
def test_other_cycles_through_a_random_attribute(extra: str, first_line: str) -> None:
    text = "s = {a, b}.\nx : s.\ny : s.\n" + extra + "[r] random(x).\n"
    if "random(y)" not in extra:
        text += "[q] random(y).\n"
    with pytest.raises(KnowledgeError) as info:
        parse_plog(text, "c.plog")
    assert info.value.first_line() == first_line


def test_recursion_among_ordinary_rules_alone_is_fine() -> None:
    program = parse_plog(
        "s = {a, b}.\nx : s.\n[r] random(x).\n[r] pr(x=a | p) = 1/4.\n"
        "p :- q.\nq :- p.\n",
        "ok.plog",
    )
    # p never holds (least model), so the pr-atom does not apply: uniform.
    assert program.compile().probability(parse_query("P(x=a)")) == pytest.approx(0.5)


def test_a_probability_below_the_smallest_double_is_refused() -> None:
    """QA 23: pr(x=a) = 1/10^400 became 0.0 in ProbLog, and a query given
    x=a said "no possible world has all of it" (the world exists)."""
    tiny = "1/1" + "0" * 400
    with pytest.raises(KnowledgeError) as info:
        parse_plog(f"s = {{a, b}}. x : s. random(x). pr(x=a) = {tiny}.", "x.plog")
    assert info.value.first_line().startswith("x.plog:1:41: error: probability 1/10000000")
    assert "below 2.2e-308" in info.value.first_line() and info.value.hint
    # the smallest normal double and above are kept exactly as written
    ok = parse_plog("s = {a, b}. x : s. random(x). pr(x=a) = 1/" + str(10**300) + ".", "x.plog")
    assert ok is not None
