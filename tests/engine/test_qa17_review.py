"""Review of the QA 17 fixes (7d570cd..4f9d84f): regressions the reviewer
found, each reproduced from /tmp/s17/rev1 (its REPRO.md item in brackets).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import engine.asp as asp_module
from engine.asp import AspProgram


# ------------------------------------- [1] a rebuild never re-runs a #script
def script_program(log: Path) -> str:
    # The script's top-level code appends one line to `log` each time clingo
    # is given it: the number of lines is the number of times it ran.
    return (
        "#script (python)\n"
        f"open({str(log)!r}, 'a').write('ran\\n')\n"
        "import clingo\n"
        "def inc(x):\n"
        "    return clingo.Number(x.number + 1)\n"
        "#end.\n"
        "item(1..50).\n"
        "succ(X, @inc(X)) :- item(X).\n"
    )


def test_a_program_with_a_script_is_never_rebuilt(tmp_path: Path) -> None:
    log = tmp_path / "runs.log"
    program = AspProgram(program=script_program(log), allow_scripts=True)
    for i in range(400):
        x = i % 50 + 1
        answers = program.query(f"succ({x}, Y)")
        assert [b["Y"].number for b in answers] == [x + 1]
    # 864a362 replayed the script at each rebuild (28 runs in the reviewer's
    # 300 queries); it must run once, as given
    assert log.read_text().splitlines() == ["ran"]
    assert program.rebuilds == 0


def test_a_script_in_an_included_file_also_stops_rebuilds(tmp_path: Path) -> None:
    log = tmp_path / "runs.log"
    (tmp_path / "s.lp").write_text(
        f"#script (python)\nopen({str(log)!r}, 'a').write('ran\\n')\n#end.\n"
    )
    main = tmp_path / "m.lp"
    main.write_text('#include "s.lp".\nitem(1..5).\n')
    program = AspProgram([main], allow_scripts=True)
    for i in range(400):
        assert program.query(f"item({i % 5 + 1})") == [{}]
    assert log.read_text().splitlines() == ["ran"]
    assert program.rebuilds == 0


def test_a_program_without_scripts_is_still_rebuilt() -> None:
    # (the same queries without the script: the rebuild of 864a362 still runs)
    program = AspProgram(program="item(1..50). succ(X, X + 1) :- item(X).")
    for i in range(400):
        x = i % 50 + 1
        assert [b["Y"].number for b in program.query(f"succ({x}, Y)")] == [x + 1]
    assert program.rebuilds >= 1


def test_a_failed_rebuild_is_not_retried_at_every_query(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    program = AspProgram(program="item(1..50). succ(X, X + 1) :- item(X).")
    program.ground()
    real = asp_module._ground_interruptibly
    attempts: list[int] = []
    done = [0]

    def failing(ctl, parts):  # type: ignore[no-untyped-def]
        if ctl is not program.control:  # (a rebuild's new control)
            attempts.append(done[0])
            raise RuntimeError("replay failed")
        return real(ctl, parts)

    monkeypatch.setattr(asp_module, "_ground_interruptibly", failing)
    for i in range(400):
        x = i % 50 + 1
        assert [b["Y"].number for b in program.query(f"succ({x}, Y)")] == [x + 1]
        done[0] += 1
    assert program.rebuilds == 0
    assert program.failed_rebuilds == len(attempts) >= 1
    # Before the fix the estimate was not reset: once it first asked for a
    # rebuild, every later query tried again (1968 of the reviewer's 2000).
    # Reset and with twice the threshold after each failure, the tries are
    # few and ever further apart.
    assert len(attempts) <= 20
    gaps = [b - a for a, b in zip(attempts, attempts[1:])]
    assert all(g > 1 for g in gaps)


def test_each_program_runs_its_script_once(tmp_path: Path) -> None:
    # (clingo's enable_python, called by each program with allow_scripts,
    # registered the script runner again: a second program's script ran twice,
    # a third's three times -- a REPL's :reload added one run each time)
    for n in range(3):
        log = tmp_path / f"runs{n}.log"
        program = AspProgram(program=script_program(log), allow_scripts=True)
        assert program.query("succ(1, 2)") == [{}]
        assert log.read_text().splitlines() == ["ran"]


# --------------------------------------- [2] `:load ""` is not the current folder
@pytest.mark.parametrize("typed", ['""', "''"])
def test_load_of_an_empty_path_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, typed: str
) -> None:
    import io

    from engine.repl import Session, run_repl

    kb = tmp_path / "kb"
    kb.mkdir()
    (kb / "a.lp").write_text("c.\n")
    here = tmp_path / "here"
    here.mkdir()
    (here / "other.lp").write_text("item(x).\n")
    monkeypatch.chdir(here)  # (c91d674 loaded this folder: shlex gives [''])
    out, err = io.StringIO(), io.StringIO()
    status = run_repl(Session.open(kb), stdin=io.StringIO(f":load {typed}\nc\nitem(x)\n"),
                      stdout=out, stderr=err, interactive=False)
    assert status == 0
    assert err.getvalue().splitlines()[0] == "error: usage: :load PATH"
    # the session goes on, without other.lp (c91d674: "loaded  (2 files ...)")
    assert out.getvalue() == "yes\nno\n"


# ------------------------- [3] several_answer_sets counts, reads no atoms
@pytest.mark.parametrize(("text", "several"), [
    ("{ a; b } = 1.", True),        # {a}, {b}
    ("a. b :- a.", False),          # {a, b} only
    (":- a. a.", False),            # no answer set
    # optimal ones only: {a} and {b} cost 1, {a, b} 2 (from test_qa17_asp)
    ("{ a; b }. :- not a, not b. :~ a. [1,a] :~ b. [1,b]", True),
    ("1 { p(1..3) } 1. #minimize { X : p(X) }.", False),  # p(1) alone costs 1
])
def test_several_answer_sets_counts_without_reading_atoms(
    monkeypatch: pytest.MonkeyPatch, text: str, several: bool
) -> None:
    import clingo

    program = AspProgram(program=text)
    program.ground()

    def no_symbols(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("a model's atoms were read")

    # (4f9d84f built every atom of up to two models to count them: +23 % on
    # the reviewer's 200k-fact knowledge base for one query)
    monkeypatch.setattr(clingo.Model, "symbols", no_symbols)
    assert program.several_answer_sets() is several


# ------------------- [4] --json: the JSON alone on stdout, the note on stderr
def test_json_answer_with_the_note_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    from engine.cli import main

    kb = tmp_path / "pick"
    kb.mkdir()
    (kb / "a.lp").write_text("item(coffee; tea). { pick(X) : item(X) } = 1.\n")
    assert main(["query", str(kb), "pick(coffee)", "--json"]) == 0
    out, err = capsys.readouterr()
    # (as docs/kb-language.md 'ASP queries' says; it said "no note")
    assert json.loads(out) == {"query": "pick(coffee)", "kind": "asp", "mode": "cautious",
                               "holds": False, "answers": []}
    assert err == ("note: not true in every answer set; there are several answer sets: "
                   "`--mode brave` asks for some\n")


# -------------- [5] only evidence/2 and prior_evidence/2 read as the prior's
@pytest.mark.parametrize("fact", ["prior_evidence(time, morning).", "evidence(time, morning).",
                                  "prior_evidence(location, d1)."])
def test_an_unused_evidence_fact_of_arity_2_is_an_error(tmp_path: Path, fact: str) -> None:
    from engine.compile import check_kb
    from tests.engine.test_qa17_author import DRAWER, DRAWER_PLOG, _kb

    kb = _kb(tmp_path, DRAWER + "initial(plog).\n" + fact + "\n", DRAWER_PLOG)
    [problem] = check_kb(kb)
    name = fact.split("(")[0]
    assert problem.message.startswith(
        f"`{name}/2` is not in the model vocabulary and no rule uses it: "
        "the evidence for `initial(plog)` is not written in a knowledge base")


@pytest.mark.parametrize("fact", ["evidence(log1, growl, left).", "evidence(log1).",
                                  "prior_evidence(a, b, c, d)."])
def test_evidence_facts_of_other_arities_are_the_kbs_own(tmp_path: Path, fact: str) -> None:
    # (98aa780 refused every arity: the reviewer's tig KB, a Tiger with a
    # log of evidence(Log, Sound, Side) facts, failed `kbsdm check`)
    from engine.compile import check_kb
    from tests.engine.test_qa17_author import DRAWER, DRAWER_PLOG, _kb

    kb = _kb(tmp_path, DRAWER + "initial(plog).\n" + fact + "\n", DRAWER_PLOG)
    assert check_kb(kb) == []


# -------- [6] no mass left for an attribute's value: the error, no warning
def test_evidence_leaving_an_attribute_no_value_is_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import warnings

    from engine.cli import main
    from engine.errors import EngineWarning
    from tests.engine.test_qa17_author import DRAWER, EXISTS_PLOG, _kb, _line

    model = DRAWER.replace("observable(time).", "") + "initial(plog).\n"
    kb = _kb(tmp_path, model, EXISTS_PLOG)
    # exists=no: `[l] random(location) :- exists = yes.` holds in no world left,
    # so location has a value with probability 0 (367f9ed warned that the
    # marginal "is renormalised over the worlds where it has one", then failed)
    with warnings.catch_warnings():
        warnings.simplefilter("error", EngineWarning)
        status = main(["compile", str(kb), "--evidence", "exists=no",
                       "-o", str(tmp_path / "x.pomdp")])
    out, err = capsys.readouterr()
    assert status == 1 and not (tmp_path / "x.pomdp").exists()
    assert "warning" not in err and "renormalised" not in err
    [error] = [line for line in err.splitlines() if "error:" in line]
    assert error == (
        f"{kb / 'model.lp'}:{_line(kb, 'initial(plog)')}:1-15: error: `initial(plog)`: the P-log "
        "attribute `location` has a value in no possible world given the evidence, so the "
        "initial belief gives probability 0 to every valid state")


DERIVED_PLOG = """\
drawers = {d1, d2}.
yesno = {yes, no}.
exists : yesno.
location : drawers.
[e] random(exists).
location = d1 :- exists = yes.
"""


@pytest.mark.parametrize(("plog", "why"), [
    ("EXISTS_PLOG", "its `random` rule holds in no world left"),
    # (only an ordinary rule gives `location` a value: it has no random rule,
    # which the hint named before)
    (DERIVED_PLOG, "no rule gives it a value in any world left"),
])
def test_the_hint_says_why_the_attribute_has_no_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], plog: str, why: str
) -> None:
    from engine.cli import main
    from tests.engine import test_qa17_author as author

    text = getattr(author, plog) if plog == "EXISTS_PLOG" else plog
    model = author.DRAWER.replace("observable(time).", "") + "initial(plog).\n"
    kb = author._kb(tmp_path, model, text)
    status = main(["compile", str(kb), "--evidence", "exists=no",
                   "-o", str(tmp_path / "x.pomdp")])
    err = capsys.readouterr().err
    assert status == 1
    assert f"hint: {why}: give evidence under which `location` has a value" in err


# ------- [8] marginal() of an attribute that may have no value: its mass
def test_marginal_says_the_mass_without_a_value(tmp_path: Path) -> None:
    from engine.plog import load_plog, parse_query
    from tests.engine.test_qa17_author import EXISTS_PLOG

    (tmp_path / "w.plog").write_text(EXISTS_PLOG)
    compiled = load_plog([tmp_path / "w.plog"]).compile()
    # By hand: exists uniform; location has a value only where exists=yes,
    # then d1 8/10, d2 2/10 (indifference): d1 1/2*8/10 = 0.4, d2 1/2*2/10 = 0.1,
    # no value P(exists=no) = 0.5.  The plain rows sum to P(has a value) = 0.5.
    plain = compiled.marginal("location")
    assert plain == pytest.approx({"d1": 0.4, "d2": 0.1}, abs=1e-12)
    full = compiled.marginal("location", no_value=True)
    assert full == pytest.approx({"d1": 0.4, "d2": 0.1, None: 0.5}, abs=1e-12)
    assert sum(full.values()) == pytest.approx(1.0, abs=1e-12)
    # exists=no: no world where it has a value; do(exists=yes): always one
    assert compiled.marginal("location", {"exists": "no"}, no_value=True) == pytest.approx(
        {"d1": 0.0, "d2": 0.0, None: 1.0}, abs=1e-12)
    assert compiled.marginal("location", do={"exists": "yes"}, no_value=True) == pytest.approx(
        {"d1": 0.8, "d2": 0.2, None: 0.0}, abs=1e-12)
    # location != d1 reads "has a value, and not d1" (strong negation): d2 only
    query = parse_query("P(location=d1 | location!=d1)")
    assert compiled.marginal_given("location", query, no_value=True) == pytest.approx(
        {"d1": 0.0, "d2": 1.0, None: 0.0}, abs=1e-12)
    # an attribute with a value in every world: None holds 0.0
    assert compiled.marginal("exists", no_value=True) == pytest.approx(
        {"yes": 0.5, "no": 0.5, None: 0.0}, abs=1e-12)
