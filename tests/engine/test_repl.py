"""Tests for engine.repl: the query session, the line interpreter and the
terminal REPL driven through a pseudo-terminal as a user would drive it."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from engine.errors import EngineError, UnknownName
from engine.repl import Session, format_table, is_probabilistic, run_repl

REPO = Path(__file__).resolve().parents[2]

ENTITIES = """\
sort(item).
sort(recipient).
item(coffee). item(tea).
recipient(alice).
#external here(X) : item(X).
deliverable(X) :- item(X), here(X).
served(X) :- item(X), ordered(X).
#defined ordered/1.
% Solving is hard (pigeonhole 12 -> 11) only while `hard` is true.
#external hard.
pigeon(1..12). hole(1..11).
1 { in(P, H) : hole(H) } 1 :- pigeon(P), hard.
:- in(P1, H), in(P2, H), P1 < P2, hard.
"""

PLOG = """\
coins = {heads, tails}.
coin : coins.
[r] random(coin).
[r] pr(coin = heads) = 3/10.
"""


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    root = tmp_path / "kb"
    root.mkdir()
    (root / "entities.lp").write_text(ENTITIES)
    return root


def values(answer, var: str = "X") -> list[str]:
    index = answer.variables.index(var)
    return [row[index] for row in answer.rows]


# ------------------------------------------------------------------ session
def test_session_asp_queries(kb: Path) -> None:
    session = Session.open(kb)
    answer = session.ask("?- item(X).")
    assert answer.variables == ("X",) and values(answer) == ["coffee", "tea"]
    assert answer.render() == "X\n------\ncoffee\ntea\n(2 answers)"
    assert session.ask("item(coffee)").render() == "yes"
    assert session.ask("item(cake)").render() == "no"
    assert session.ask("deliverable(X)").render() == "no"
    assert session.ask("deliverable(X)").variables == ("X",)


def test_assert_external_switches_without_grounding(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    session = Session.open(kb)
    program = session.asp()
    grounded: list[str] = []
    real_ground = program.control.ground

    def spy(parts, *args, **kwargs):
        grounded.extend(name for name, _ in parts)
        return real_ground(parts, *args, **kwargs)

    monkeypatch.setattr(program.control, "ground", spy)
    assert session.assert_fact("here(coffee).") == "external"
    assert session.asp() is program
    assert values(session.ask("deliverable(X)")) == ["coffee"]
    assert session.retract_fact("here(coffee)") == "external"
    assert session.ask("deliverable(X)").rows == ()
    # Only the queries' own parts were grounded, never the KB again.
    assert grounded and all(name.startswith("__kbsdm_q") for name in grounded)


def test_parameters_are_set_before_grounding(tmp_path: Path) -> None:
    # `#external param(N, V)` is a run-time parameter in a session, as in `kbsdm compile`:
    # false unless set (the object KB's free query parameters made every query ground
    # for minutes); `:assert param(N, V).` sets one, checked against the declared values.
    (tmp_path / "kb.lp").write_text(
        "colour(red; blue). #external param(query, C) : colour(C).\n"
        "factor(C) :- param(query, C).\n"
    )
    session = Session.open(tmp_path, params={"query": ["red"]})
    assert values(session.ask("factor(X)")) == ["red"]
    assert session.assert_fact("param(query, blue).") == "parameter"
    assert values(session.ask("factor(X)")) == ["blue", "red"]
    assert session.parameter_atoms() == ["param(query,red)", "param(query,blue)"]
    with pytest.raises(UnknownName, match="parameter `query` cannot be `green`"):
        session.assert_fact("param(query, green)")
    assert session.params == {"query": ["red", "blue"]}  # unchanged by the refused one
    assert values(session.ask("factor(X)")) == ["blue", "red"]
    assert session.retract_fact("param(query, red)") == "parameter"
    assert values(session.ask("factor(X)")) == ["blue"]
    assert Session.open(tmp_path).ask("factor(X)").rows == ()


def test_assert_plain_fact_takes_part_in_kb_rules(kb: Path) -> None:
    session = Session.open(kb)
    assert session.ask("served(X)").rows == ()
    assert session.assert_fact("ordered(tea)") == "fact"
    # `served/1` is a rule of the KB: the new fact must reach it.
    assert values(session.ask("served(X)")) == ["tea"]
    assert session.facts == ["ordered(tea)"]
    session.retract_fact("ordered(tea).")
    assert session.ask("served(X)").rows == ()
    with pytest.raises(UnknownName, match="was not asserted in this session"):
        session.retract_fact("item(coffee)")
    with pytest.raises(EngineError, match="is not a ground atom"):
        session.assert_fact("ordered(X")


def test_facts_and_externals_survive_reload(kb: Path) -> None:
    session = Session.open(kb)
    session.assert_fact("ordered(tea)")
    session.assert_fact("here(tea)")
    (kb / "entities.lp").write_text(ENTITIES + "item(cake).\n")
    session.reload()
    assert values(session.ask("item(X)")) == ["cake", "coffee", "tea"]
    assert values(session.ask("served(X)")) == ["tea"]
    assert values(session.ask("deliverable(X)")) == ["tea"]


def test_add_entity_is_persisted_and_seen(kb: Path) -> None:
    session = Session.open(kb)
    added, message = session.add_entity("item", "phone")
    assert added and message == f"added item(phone) to {kb / 'learned.lp'}"
    assert values(session.ask("item(X)")) == ["coffee", "phone", "tea"]
    assert (kb / "learned.lp").read_text().endswith("item(phone).\n")
    added, message = session.add_entity("item", "coffee")
    assert (
        not added
        and message == f"item(coffee) already exists ({kb / 'entities.lp'}:3:1)"
    )
    assert session.entities("item") == {"item": ["coffee", "tea", "phone"]}
    session.remove_entity("item", "phone")
    assert values(session.ask("item(X)")) == ["coffee", "tea"]


def test_add_entity_is_refused_in_a_session_of_single_files(kb: Path) -> None:
    # (before: written to the learned.lp beside the file, which the session
    # never loads, so the entity was not seen)
    session = Session.open(kb / "entities.lp")
    with pytest.raises(EngineError, match="no knowledge base folder to edit"):
        session.add_entity("item", "phone")
    assert not (kb / "learned.lp").exists()
    assert values(session.ask("item(X)")) == ["coffee", "tea"]  # the session goes on


def test_load_adds_files(kb: Path, tmp_path: Path) -> None:
    extra = tmp_path / "extra.lp"
    extra.write_text("item(cake).\n")
    session = Session.open(kb)
    session.load(extra)
    assert values(session.ask("item(X)")) == ["cake", "coffee", "tea"]
    with pytest.raises(EngineError, match="no such knowledge file or folder"):
        session.load(tmp_path / "missing.lp")
    assert values(session.ask("item(X)")) == ["cake", "coffee", "tea"]


def test_load_refuses_what_holds_no_knowledge(kb: Path, tmp_path: Path) -> None:
    """Reference (QA 16c, #8): `:load /proc` (no .lp or .plog in it) said
    "loaded /proc (5 files in the session)" and `:load /dev/null` "no such
    knowledge file or folder"; both are refused and the session goes on."""
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "notes.txt").write_text("item(cake).\n")  # not a knowledge file of a folder
    status, out, err = run_lines(
        Session.open(kb), f":load {empty}\n:load {os.devnull}\nitem(X).\n"
    )
    assert status == 0
    assert error_lines(err) == [
        f"error: {empty} holds no knowledge files (.lp or .plog)",
        f"{os.devnull}: error: not a knowledge file (.lp or .plog)",
    ]
    assert out.splitlines()[-1] == "(2 answers)"  # coffee, tea of ENTITIES


def test_probabilistic_query(kb: Path) -> None:
    import engine.plog  # noqa: F401  (first-party: a broken import fails, not skips)
    (kb / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    answer = session.ask("P(coin=heads)")
    assert answer.probability == pytest.approx(0.3)  # the pr-atom itself
    # 1 - 3/10 by P-log's indifference for the remaining value.
    assert session.ask("?{coin=tails}.").probability == pytest.approx(0.7)
    assert answer.render() == "P(coin=heads) = 0.300000"
    assert session.marginal("coin") == pytest.approx({"heads": 0.3, "tails": 0.7})
    # Evidence on the attribute itself, and an intervention, pin it down.
    assert session.marginal("coin | coin=tails") == pytest.approx(
        {"heads": 0, "tails": 1}
    )
    assert session.marginal("coin | do(coin=heads)") == pytest.approx(
        {"heads": 1, "tails": 0}
    )
    with pytest.raises(EngineError, match="cannot read the conditions `coin is heads`: expected `=` or `!=`, found `is`"):
        session.marginal("coin | coin is heads")
    assert "coin" in session.words() and "heads" in session.words()


def test_marginal_reads_its_conditions_as_p_queries_do(kb: Path) -> None:
    (kb / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    # (before: `!=` and attributes with arguments were "cannot read", and a
    # repeated attribute kept its last value silently)
    assert session.marginal("coin | coin != heads") == pytest.approx({"heads": 0, "tails": 1})
    assert session.marginal("coin | obs(coin != tails)") == pytest.approx({"heads": 1, "tails": 0})
    with pytest.raises(EngineError, match="evidence has probability zero"):
        session.marginal("coin | coin=heads, coin=tails")
    with pytest.raises(EngineError, match="cannot read the conditions `obs\\(coin=heads`"):
        session.marginal("coin | obs(coin=heads")
    with pytest.raises(EngineError, match="unknown attribute `con`"):
        session.marginal("con | coin=heads")
    # attributes with arguments (tests/kb/cases/plog_parameters.plog, by hand there:
    # P(occupied(r1)=yes | light(r1)=yes) = 3/4, P(occupied(r1)=yes | alarm=no) = 1/28)
    rooms = Session.open(REPO / "tests" / "kb" / "cases" / "plog_parameters.plog")
    assert rooms.marginal("occupied(r1) | light(r1)=yes") == pytest.approx({"yes": 0.75, "no": 0.25})
    assert rooms.marginal("occupied(r1) | alarm != yes")["yes"] == pytest.approx(1 / 28)


def test_marginal_shows_the_mass_of_worlds_where_the_attribute_has_no_value() -> None:
    """`x` of tests/kb/cases/plog_neq_no_value.plog is random only when y = a:
    by hand (that file's header) x has no value with probability 1/2, x = a
    1/4, b 1/8, c 1/8; given y = b it never has one, given y = a always."""
    session = Session.open(REPO / "tests" / "kb" / "cases" / "plog_neq_no_value.plog")
    assert session.marginal("x", no_value=True) == pytest.approx(
        {"a": 0.25, "b": 0.125, "c": 0.125, None: 0.5})
    assert session.marginal("x | y=b", no_value=True) == pytest.approx(
        {"a": 0, "b": 0, "c": 0, None: 1})
    assert session.marginal("x | y=a", no_value=True)[None] == pytest.approx(0)
    assert session.marginal("y", no_value=True) == {**session.marginal("y"), None: 0.0}
    status, out, err = run_lines(session, ":marginal x\n:marginal x | y=a\n")
    assert status == 0 and err == ""
    rows = [line.split() for line in out.splitlines() if line.strip()]
    assert ["(no", "value)", "0.500000"] in rows
    # given y = a the attribute always has a value: no such row
    assert sum(r[:2] == ["(no", "value)"] for r in rows) == 1


@pytest.mark.parametrize(
    ("text", "detail"),
    [
        ("| coin=heads", "the attribute is missing"),
        ("coin |", "nothing follows `|`: give the conditions or leave out the `|`"),
        ("coin |   ", "nothing follows `|`: give the conditions or leave out the `|`"),
    ],
)
def test_marginal_without_attribute_or_conditions_is_a_usage_error(
    kb: Path, text: str, detail: str
) -> None:
    """Reference (QA 16c, #4): `:marginal | x=a` said "unknown attribute ``"
    and `:marginal x |` was accepted, while `P(x=a | )` is a syntax error."""
    (kb / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    with pytest.raises(EngineError) as info:
        session.marginal(text)
    # the usage line is that of COMMANDS[":marginal"]
    assert info.value.first_line() == "error: usage: :marginal ATTR [| a=v, do(b=w)]"
    assert info.value.details == (detail,)


def test_queries_may_end_in_a_comment_and_keep_their_columns(kb: Path) -> None:
    from engine.errors import KBSyntaxError

    (kb / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    # (before: the period added after the text fell inside the comment)
    assert values(session.ask("item(X) % the items")) == ["coffee", "tea"]
    answer = session.ask("P(coin=heads) % the prior")
    assert answer.probability == pytest.approx(0.3)
    # the answer shows the query, not its comment (it printed `P(coin=heads) % the prior = 0.3`)
    assert answer.render() == "P(coin=heads) = 0.300000"
    assert session.ask("?{coin=heads}. % again").render() == "?{coin=heads} = 0.300000"
    # the end of the text is named as such, at its column (leading blanks counted)
    with pytest.raises(KBSyntaxError) as err:
        session.ask("   P(coin=heads")
    assert err.value.first_line() == "<query>:1:16: error: expected `)` or `,`, found the end of the query"
    with pytest.raises(KBSyntaxError) as err:
        session.ask("  item(X")
    assert err.value.first_line() == "<query>:1:9: error: syntax error, unexpected end of query, expecting ) or ;"


def test_a_tiny_probability_is_not_shown_as_zero() -> None:
    from engine.repl import format_probability

    assert format_probability(1e-24) == "1e-24" and format_probability(0.0) == "0.000000"
    assert format_probability(0.3) == "0.300000" and format_probability(4.9e-7) == "4.9e-07"
    assert format_probability(6e-7) == "0.000001"  # (six decimals show it)


def test_probabilistic_query_without_plog_files(kb: Path) -> None:
    with pytest.raises(EngineError, match=r"no P-log files \(\*\.plog\)"):
        Session.open(kb).ask("P(coin=heads)")


def test_helpers() -> None:
    assert is_probabilistic("P(a=b)") and is_probabilistic(" ?{a=b} | obs(c=d).")
    assert not is_probabilistic("?- p(X).") and not is_probabilistic("pick(X)")
    assert format_table(("a", "long"), [("xyz", "1")]) == "a    long\n---  ----\nxyz  1"


def test_words_for_completion(kb: Path) -> None:
    words = Session.open(kb).words()
    assert {"item", "deliverable", "coffee", "alice"} <= set(words)
    assert not any(w.startswith("__kbsdm") for w in words)


def test_marginal_completes_attributes_only(kb: Path) -> None:
    """QA 23: `:marginal ra` offered `random`, a predicate; only attributes name a marginal."""
    session = Session.open(kb)
    assert session.attribute_words() == []  # (no .plog file)
    (kb / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    assert session.attribute_words() == sorted(session.plog().attributes)
    assert set(session.attribute_words()) < set(session.words())


# ------------------------------------------------- line interpreter (no TTY)
def error_lines(err: str) -> list[str]:
    """The error lines of the REPL's stderr, without the hint line under some
    (shown since QA 21; test_an_error_shows_its_hint_on_the_next_line checks it)."""
    return [line for line in err.splitlines() if not line.startswith("  hint: ")]


def run_lines(session: Session, lines: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    status = run_repl(
        session, stdin=io.StringIO(lines), stdout=out, stderr=err, interactive=False
    )
    return status, out.getvalue(), err.getvalue()


def test_bad_input_never_kills_the_loop(kb: Path) -> None:
    status, out, err = run_lines(
        Session.open(kb),
        "item(X\n:bogus\n:assert item(X\n:add itme cake\n:add item Cake\n:mode sometimes\n"
        ":retract nothing(here)\nP(coin=heads)\n:why\nitem(coffee).\n",
    )
    assert status == 0
    assert error_lines(err) == [
        "<query>:1:7: error: syntax error, unexpected end of query, expecting ) or ;",
        "error: unknown command `:bogus`; `:help` lists the commands",
        "error: `item(X` is not a ground atom",
        "error: unknown sort `itme`",
        "error: `Cake` is not a valid entity name",
        "error: unknown mode `sometimes`",
        "error: `nothing(here)` was not asserted in this session",
        "error: the knowledge base has no P-log files (*.plog) for probabilistic queries",
    ]
    # :why shows the full diagnostic of the last error, then the loop goes on.
    assert (
        out.splitlines()[0]
        == "error: the knowledge base has no P-log files (*.plog) for probabilistic queries"
    )
    assert out.splitlines()[-1] == "yes"


def test_broken_kb_reported_at_start_and_fixed_by_reload(kb: Path) -> None:
    good = (kb / "entities.lp").read_text()
    (kb / "entities.lp").write_text("item(coffee)\nitem(tea).\n")
    session = Session.open(kb)
    stdin = io.StringIO("item(X).\n:reload\nitem(X).\n")
    out, err = io.StringIO(), io.StringIO()

    # Fix the file between the first query and :reload, as a user would.
    lines = iter(stdin.read().splitlines(keepends=True))

    def feed():
        yield next(lines)
        (kb / "entities.lp").write_text(good)
        yield from lines

    status = run_repl(session, stdin=feed(), stdout=out, stderr=err, interactive=False)  # type: ignore[arg-type]
    assert status == 0
    first = f"{kb / 'entities.lp'}:2:1-5: error: syntax error, unexpected <IDENTIFIER>"
    assert error_lines(err.getvalue()) == [first, first]
    assert out.getvalue().splitlines()[0] == "reloaded 1 files"
    assert out.getvalue().splitlines()[-1] == "(2 answers)"


def test_quit_command(kb: Path) -> None:
    status, out, _ = run_lines(Session.open(kb), ":quit\nitem(coffee).\n")
    assert status == 0 and out == ""


def test_commands_without_arguments_refuse_extra_words(kb: Path) -> None:
    """Reference (QA 16c, #3): `:quit now please` quit and `:facts bogus`,
    `:reload bogus arg`, `:help me`, `:predicates x`, `:why x` ran as if the
    words were not there; they are usage errors (the usage lines of
    COMMANDS) and the loop goes on to answer `item(coffee).`.  None of them
    is documented with an argument (`:help` in COMMANDS and README.md)."""
    status, out, err = run_lines(
        Session.open(kb),
        ":quit now please\n:facts bogus\n:reload bogus arg\n:help me\n:predicates x\n"
        ":why x\n:entities item recipient\nitem(coffee).\n",
    )
    assert status == 0
    assert error_lines(err) == [
        "error: usage: :quit",
        "error: usage: :facts",
        "error: usage: :reload",
        "error: usage: :help",
        "error: usage: :predicates",
        "error: usage: :why",
        "error: usage: :entities [SORT]",
    ]
    assert out.splitlines() == ["yes"]


def test_piped_stdin_subprocess(kb: Path) -> None:
    """Not a TTY: the REPL reads line by line, no prompt_toolkit involved."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, "-m", "engine", "repl", str(kb)],
        input="item(X).\n:assert here(tea).\ndeliverable(X).\nbad(\n:facts\n",
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 0
    assert proc.stdout.splitlines() == [
        "X",
        "------",
        "coffee",
        "tea",
        "(2 answers)",
        "asserted here(tea) (external: no grounding)",
        "X",
        "---",
        "tea",
        "(1 answer)",
        "atom       how",
        "---------  -------------",
        "here(tea)  external=true",
    ]
    assert error_lines(proc.stderr) == [
        "<query>:1:5: error: syntax error, unexpected end of query, expecting ) or ;"
    ]


# ------------------------------------------------------- pseudo-terminal
PROMPT = r"\?-"
#: Output starts on a fresh line, or right after prompt_toolkit's
#: "bracketed paste off" sequence when it left the input line.
START = r"(?:\r\n|\x1b\[\?2004l)"


def settle(child) -> None:
    """Wait for the prompt and let prompt_toolkit put the tty in raw mode, so
    control characters reach it as keys (not as tty signals)."""
    child.expect(PROMPT)
    time.sleep(0.4)


def test_repl_in_a_pseudo_terminal(kb: Path, tmp_path: Path) -> None:
    import pexpect  # (a dev dependency: a broken install fails, not skips)
    history = tmp_path / "history"
    env = {
        **os.environ,
        "TERM": "xterm",
        "KBSDM_HISTORY": str(history),
        "PYTHONPATH": str(REPO),
        "PROMPT_TOOLKIT_NO_CPR": "1",
    }
    child = pexpect.spawn(
        sys.executable,
        ["-m", "engine", "repl", str(kb)],
        env=env,
        encoding="utf-8",
        timeout=30,
        dimensions=(40, 120),
        cwd=str(tmp_path),
    )
    try:
        child.expect("Type :help for help")
        settle(child)
        child.sendline("?- item(X).")
        child.expect(r"coffee\r\ntea\r\n\(2 answers\)")
        settle(child)
        child.sendline("item(X")  # bad: a one-line diagnostic, prompt returns
        child.expect(
            r"<query>:1:7: error: syntax error, unexpected end of query, expecting \) or ;"
        )
        settle(child)
        child.sendline(":assert here(coffee).")
        child.expect(r"asserted here\(coffee\) \(external: no grounding\)")
        settle(child)
        child.sendline("deliverable(X).")
        child.expect(r"coffee\r\n\(1 answer\)")
        settle(child)
        child.sendline(":add item lamp")
        child.expect(r"added item\(lamp\) to .*learned\.lp")
        settle(child)
        child.sendline(":add sortless lamp")
        child.expect(r"error: unknown sort `sortless`")
        settle(child)
        # Tab completion of a predicate: "deliv<Tab>" becomes "deliverable".
        child.send("deliv")
        time.sleep(0.4)
        child.send("\t")
        time.sleep(0.4)
        child.sendline("(lamp).")
        child.expect(START + r"no\r\n")
        settle(child)
        # Ctrl-C on a half-typed line clears it.
        child.send("garbage(")
        time.sleep(0.3)
        child.sendcontrol("c")
        settle(child)
        child.sendline("item(lamp).")
        child.expect(START + r"yes\r\n")
        settle(child)
        # Ctrl-C cancels a running query (pigeonhole: minutes of search).
        child.sendline(":assert hard.")
        child.expect(r"asserted hard")
        settle(child)
        child.sendline("pigeon(1).")
        time.sleep(1.0)
        child.sendcontrol("c")
        child.expect("interrupted")
        settle(child)
        child.sendline(":retract hard.")
        child.expect(r"retracted hard")
        settle(child)
        child.sendline("pigeon(12).")
        child.expect(START + r"yes\r\n")
        settle(child)
        # Ctrl-C during a query's grounding (343 million instances, none true:
        # about 40 s) cancels it too; the grounder runs on in the background,
        # and the next query grounds the files again; the exit steps past it
        child.sendline(r"X = 1..700, Y = 1..700, Z = 1..700, (X + Y + Z) \ 7 = 9.")
        time.sleep(1.0)
        child.sendcontrol("c")
        child.expect("interrupted")
        child.expect("the next query grounds the files again")
        settle(child)
        child.sendline("item(lamp).")
        child.expect(START + r"yes\r\n")
        settle(child)
        child.sendcontrol("d")
        child.expect(pexpect.EOF)
    finally:
        child.close()
    assert child.exitstatus == 0, child.before
    assert (kb / "learned.lp").read_text().endswith("item(lamp).\n")
    lines = history.read_text()
    assert (
        "+?- item(X)." in lines
        and "+item(lamp)." in lines
        and "+deliverable(lamp)." in lines
    )


def test_probabilistic_lines(kb: Path) -> None:
    import engine.plog  # noqa: F401  (first-party: a broken import fails, not skips)
    (kb / "coin.plog").write_text(PLOG)
    status, out, err = run_lines(
        Session.open(kb),
        "P(coin=heads)\n:marginal coin\n:marginal coins\nP(coin=head)\n",
    )
    assert status == 0
    assert out.splitlines() == [
        "P(coin=heads) = 0.300000",
        "value  probability",
        "-----  -----------",
        "heads  0.300000",
        "tails  0.700000",
    ]
    lines = error_lines(err)
    assert len(lines) == 2
    assert lines[0].startswith("error: unknown attribute `coins`")
    assert lines[1].startswith("<query>:1:")


# ---------------------------------------------- robustness (QA D2, D3)
def test_failed_load_leaves_the_session_unchanged(kb: Path, tmp_path: Path) -> None:
    """A file that does not parse is refused at :load, once; nothing else breaks."""
    bad = tmp_path / "syn.lp"
    bad.write_text("item(a).\nitem(b) :- \n")
    session = Session.open(kb)
    status, out, err = run_lines(
        session, f":load {bad}\n?- item(coffee).\n:reload\nitem(X).\n"
    )
    assert status == 0
    assert error_lines(err) == [f"{bad}:3:1-2: error: syntax error, unexpected EOF"]
    assert out.splitlines() == ["yes", "reloaded 1 files", "X", "------", "coffee",
                                "tea", "(2 answers)"]
    assert session.paths == [kb]


def test_failed_load_of_plog_is_refused_too(kb: Path, tmp_path: Path) -> None:
    import engine.plog  # noqa: F401  (first-party: a broken import fails, not skips)
    bad = tmp_path / "bad.plog"
    bad.write_text("coins = {heads, tails}.\ncoin : coins\n")
    session = Session.open(kb)
    with pytest.raises(EngineError):
        session.load(bad)
    assert session.paths == [kb] and session.knowledge().plog_files == ()
    assert session.ask("item(coffee)").render() == "yes"


def test_os_errors_and_bugs_do_not_end_the_session(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    lock = str(kb / ".learned.lp.lock")

    def refused(self, sort: str, name: str):
        raise PermissionError(13, "Permission denied", lock)

    def buggy(self, text: str, **options: object):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(Session, "add_entity", refused)
    monkeypatch.setattr(Session, "marginal", buggy)
    status, out, err = run_lines(
        Session.open(kb), ":add recipient zoe\n:marginal coin\n:why\nitem(coffee).\n"
    )
    assert status == 0
    assert error_lines(err) == [
        f"error: cannot create {lock}: Permission denied",
        "internal error: RuntimeError: boom",
        "note: this is a bug; `kbsdm --debug repl` shows its traceback",
    ]
    assert out.splitlines() == [f"error: cannot create {lock}: Permission denied", "yes"]


def test_debug_prints_the_traceback_of_a_bug(kb: Path, monkeypatch) -> None:
    monkeypatch.setattr(Session, "marginal", lambda self, text, **options: 1 / 0)
    out, err = io.StringIO(), io.StringIO()
    status = run_repl(Session.open(kb), stdin=io.StringIO(":marginal x\nitem(tea).\n"),
                      stdout=out, stderr=err, interactive=False, debug=True)
    assert status == 0 and out.getvalue() == "yes\n"
    assert err.getvalue().startswith("Traceback (most recent call last):")
    assert err.getvalue().rstrip().endswith("internal error: ZeroDivisionError: division by zero")


def test_non_utf8_piped_input_is_an_error_line(kb: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, "-m", "engine", "repl", str(kb)],
        input=b"item(\xe9).\n:assert caf\xe9.\nitem(coffee).\n",
        capture_output=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.decode().splitlines() == ["yes"]
    assert error_lines(proc.stderr.decode()) == [
        "error: the input is not valid UTF-8 text: byte 0xe9 at column 6",
        "error: the input is not valid UTF-8 text: byte 0xe9 at column 12",
    ]


def test_non_utf8_typed_input_is_an_error_line(kb: Path, tmp_path: Path) -> None:
    import pexpect  # (a dev dependency: a broken install fails, not skips)
    env = {
        **os.environ,
        "TERM": "xterm",
        "KBSDM_HISTORY": str(tmp_path / "history"),
        "PYTHONPATH": str(REPO),
        "PROMPT_TOOLKIT_NO_CPR": "1",
    }
    child = pexpect.spawn(
        sys.executable, ["-m", "engine", "repl", str(kb)], env=env, timeout=30,
        dimensions=(40, 120), cwd=str(tmp_path),
    )
    try:
        child.expect(b"Type :help for help")
        settle(child)
        child.send(b"?- item(\xe9).\r")
        child.expect(rb"error: the input is not valid UTF-8 text: byte 0xe9 at column 9")
        settle(child)
        child.sendline(b"item(coffee).")
        child.expect(rb"yes\r\n")
        settle(child)
        child.sendcontrol("d")
        child.expect(pexpect.EOF)
    finally:
        child.close()
    assert child.exitstatus == 0


def test_loading_a_file_twice_is_refused_and_the_session_stays_usable(kb: Path, tmp_path: Path) -> None:
    # a .plog loaded twice declared its sorts twice: every later P-query failed,
    # and :reload could not undo it (QA round 2, N1)
    import engine.plog  # noqa: F401  (first-party: a broken import fails, not skips)
    extra = tmp_path / "extra"
    extra.mkdir()
    (extra / "coin.plog").write_text(PLOG)
    session = Session.open(kb)
    session.load(extra)
    for again in (extra, extra / "coin.plog"):
        with pytest.raises(EngineError, match=r"coin.plog is already in the session"):
            session.load(again)
    assert session.ask("P(coin=heads)").probability == pytest.approx(0.3)  # the pr-atom
    session.reload()
    assert session.ask("P(coin=heads)").probability == pytest.approx(0.3)


# ------------------------------------------------- QA 15: several folders
def folder(tmp_path: Path, name: str, text: str) -> Path:
    root = tmp_path / name
    root.mkdir()
    (root / "k.lp").write_text(text)
    return root


def test_entities_and_add_see_every_folder_of_the_session(tmp_path: Path) -> None:
    """Reference (QA 15, #3): with `repl A B` (or `:load B`), where only B
    declares `sort(item).`, `:entities` was empty and `:add item tea` said
    'unknown sort'; the entity goes to B's learned.lp."""
    a = folder(tmp_path, "A", "a(1).\n")
    b = folder(tmp_path, "B", "sort(item).\nitem(coffee).\n")
    status, out, err = run_lines(
        Session.open([a, b]), ":entities\n:add item tea\n?- item(X).\n:remove item tea\n"
    )
    assert status == 0 and err == ""
    assert out.splitlines() == [
        "sort  entities",
        "----  --------",
        "item  coffee",
        f"added item(tea) to {b / 'learned.lp'}",
        "X",
        "------",
        "coffee",
        "tea",
        "(2 answers)",
        f"removed item(tea) from {b / 'learned.lp'}",
    ]
    assert not (a / "learned.lp").exists()
    session = Session.open(a)
    session.load(b)
    assert session.entities() == {"item": ["coffee"]}
    assert session.add_entity("item", "cake") == (True, f"added item(cake) to {b / 'learned.lp'}")
    assert session.entities("item") == {"item": ["coffee", "cake"]}
    assert values(session.ask("item(X)")) == ["cake", "coffee"]
    assert not (a / "learned.lp").exists()
    # an entity of another folder is found there, not added again
    assert session.add_entity("item", "coffee") == (
        False, f"item(coffee) already exists ({b / 'k.lp'}:2:1)"
    )
    with pytest.raises(UnknownName) as info:
        session.add_entity("itme", "x")
    assert info.value.first_line() == "error: unknown sort `itme`"
    assert info.value.hint == "Did you mean `item`?"
    assert info.value.details == ("sorts declared in this session: item",)
    with pytest.raises(EngineError, match=r"cannot remove hand-written entity `item\(coffee\)`"):
        session.remove_entity("item", "coffee")


def test_add_to_a_sort_that_several_folders_declare(tmp_path: Path) -> None:
    a = folder(tmp_path, "A", "sort(item).\nitem(tea).\n")
    b = folder(tmp_path, "B", "sort(item).\nsort(room).\n")
    session = Session.open([a, b])
    assert session.entities() == {"item": ["tea"], "room": []}
    added, message = session.add_entity("item", "cake")
    assert added and message == (
        f"added item(cake) to {a / 'learned.lp'} "
        f"(sort `item` is declared in {a}, {b}; written to the first)"
    )
    assert session.add_entity("room", "lab") == (True, f"added room(lab) to {b / 'learned.lp'}")
    assert session.entities() == {"item": ["tea", "cake"], "room": ["lab"]}
    assert session.remove_entity("room", "lab") == f"removed room(lab) from {b / 'learned.lp'}"


def test_add_to_a_sort_declared_only_in_a_single_file(tmp_path: Path) -> None:
    a = folder(tmp_path, "A", "a(1).\n")
    single = tmp_path / "sorts.lp"
    single.write_text("sort(item).\nitem(tea).\n")
    session = Session.open([a, single])
    assert session.entities() == {"item": ["tea"]}
    with pytest.raises(EngineError) as info:
        session.add_entity("item", "cake")
    assert info.value.first_line() == (
        "error: sort `item` is not declared in a knowledge base folder of this session"
    )
    assert not (a / "learned.lp").exists()


def test_add_to_a_sort_that_is_not_a_constant_is_an_error_line(tmp_path: Path) -> None:
    """Reference (QA 16c, #2): `:add f(a) x` with `sort(f(a)).` in the KB
    wrote `f(a)(x).`, which broke the KB; it is refused at line 2 of k.lp
    (the `sort(f(a)).` fact below), and `:entities` lists `item` only."""
    a = folder(tmp_path, "A", "sort(item).\nsort(f(a)).\nitem(tea).\n")
    status, out, err = run_lines(Session.open(a), ":add f(a) x\n:entities\nitem(X).\n")
    assert status == 0
    assert error_lines(err) == [
        f"{a / 'k.lp'}:2:1: error: `f(a)` is not a sort: a sort is a plain lowercase ASP constant"
    ]
    assert out.splitlines() == [
        "sort  entities", "----  --------", "item  tea", "X", "---", "tea", "(1 answer)"
    ]
    assert not (a / "learned.lp").exists()


def test_broken_pipe_ends_the_session_quietly(tmp_path: Path) -> None:
    """Reference (QA 15, #2): `kbsdm repl | head -3` printed 'error: a file
    operation failed: Broken pipe' for each remaining line; it ends at once,
    silently, with status 1 as `kbsdm query | head` does."""
    big = folder(tmp_path, "big", "n(1..5000).\n")
    script = (
        f"yes '?- n(X).' | head -50 | {sys.executable} -m engine repl {big} "
        f"2>{tmp_path / 'err'} | head -3; echo ${{PIPESTATUS[2]}}"
    )
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    assert proc.stdout.splitlines() == ["X", "----", "1", "1"]
    assert (tmp_path / "err").read_text() == ""

    class Closed(io.StringIO):
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

    asked: list[str] = []
    session = Session.open(big)
    real_ask = session.ask

    def ask(text: str, **kwargs):
        asked.append(text)
        return real_ask(text, **kwargs)

    session.ask = ask  # type: ignore[method-assign]
    err = io.StringIO()
    with pytest.raises(BrokenPipeError):
        run_repl(session, stdin=io.StringIO("n(1).\nn(2).\nn(3).\n"), stdout=Closed(),
                 stderr=err, interactive=False)
    assert asked == ["n(1)."] and err.getvalue() == ""


# --------------------------------------------- QA 15: an unusable history
def test_history_problem_is_found_before_the_prompt(tmp_path: Path, monkeypatch) -> None:
    from engine import repl

    assert repl._history_problem(tmp_path / "new" / "history") is None
    assert (tmp_path / "new" / "history").is_file()
    assert repl._history_problem(tmp_path) == f"cannot open {tmp_path}: Is a directory"
    (tmp_path / "file").write_text("")
    assert repl._history_problem(tmp_path / "file" / "history") is not None

    def refused(self, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "open", refused)  # (a read-only home: HOME=/ as a user)
    problem = repl._history_problem(Path("/.kbsdm_history"))
    assert problem is not None and problem.endswith("/.kbsdm_history: Permission denied")


def test_history_that_fails_later_is_turned_off_once(tmp_path: Path, monkeypatch) -> None:
    import asyncio

    from prompt_toolkit.history import FileHistory

    from engine import repl

    path = tmp_path / "history"
    history = repl._file_history(path)
    history.append_string("item(X).")
    assert "+item(X)." in path.read_text() and history.problem is None
    calls: list[str] = []

    def refused(self, string: str) -> None:
        calls.append(string)
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(FileHistory, "store_string", refused)
    history.append_string("a.")
    history.append_string("b.")
    assert history.problem == f"cannot write {path}: Permission denied"
    assert calls == ["a."]  # turned off after the first failure

    folder_history = repl._file_history(tmp_path)  # loading a folder fails: no history, no error

    async def load() -> list[str]:
        return [s async for s in folder_history.load()]

    assert asyncio.run(load()) == []
    assert folder_history.problem == f"cannot open {tmp_path}: Is a directory"


def spawn_repl(kb: Path, tmp_path: Path, history: Path):
    import pexpect  # (a dev dependency: a broken install fails, not skips)
    env = {
        **os.environ,
        "TERM": "xterm",
        "KBSDM_HISTORY": str(history),
        "PYTHONPATH": str(REPO),
        "PROMPT_TOOLKIT_NO_CPR": "1",
    }
    return pexpect, pexpect.spawn(
        sys.executable, ["-m", "engine", "repl", str(kb)], env=env, encoding="utf-8",
        timeout=30, dimensions=(40, 120), cwd=str(tmp_path),
    )


def test_history_folder_gives_one_warning_and_no_tracebacks(kb: Path, tmp_path: Path) -> None:
    """Reference (QA 15, #1): KBSDM_HISTORY naming a folder printed 'Loading
    history failed Traceback ...', then 'Unhandled exception in event loop ...
    Press ENTER to continue...' after each line."""
    history = tmp_path / "somefolder"
    history.mkdir()
    pexpect, child = spawn_repl(kb, tmp_path, history)
    seen = []
    try:
        child.expect("Type :help for help")
        child.expect(f"warning: history disabled: cannot open {history}: Is a directory")
        seen.append(child.before + child.after)
        for query, answer in (("item(coffee).", "yes"), ("item(cake).", "no"),
                              ("item(tea).", "yes")):
            settle(child)
            seen.append(child.before)
            child.sendline(query)
            child.expect(START + answer + r"\r\n")
            seen.append(child.before)
        settle(child)
        child.sendcontrol("d")
        child.expect(pexpect.EOF)
        seen.append(child.before)
    finally:
        child.close()
    assert child.exitstatus == 0
    text = "".join(seen)
    assert "Traceback" not in text and "Unhandled exception" not in text
    assert "ENTER" not in text and text.count("history disabled") == 1


def test_history_that_breaks_mid_session_warns_once(kb: Path, tmp_path: Path) -> None:
    history = tmp_path / "history"
    pexpect, child = spawn_repl(kb, tmp_path, history)
    seen = []
    try:
        child.expect("Type :help for help")
        settle(child)
        child.sendline("item(coffee).")
        child.expect(START + r"yes\r\n")
        assert "+item(coffee)." in history.read_text()
        history.unlink()
        history.mkdir()  # the next line cannot be stored
        settle(child)
        child.sendline("item(cake).")
        child.expect(f"warning: history disabled: .*{history.name}: Is a directory")
        child.expect(START + r"no\r\n")
        for _ in range(2):
            settle(child)
            child.sendline("item(tea).")
            child.expect(START + r"yes\r\n")
            seen.append(child.before)
        settle(child)
        child.sendcontrol("d")
        child.expect(pexpect.EOF)
        seen.append(child.before)
    finally:
        child.close()
    assert child.exitstatus == 0
    text = "".join(seen)
    assert "history disabled" not in text and "Traceback" not in text
    assert "Unhandled exception" not in text


def test_an_interrupted_load_says_the_session_is_unchanged(kb: Path, tmp_path: Path,
                                                           monkeypatch) -> None:
    # (QA 20: Ctrl-C during `:load slow` printed "interrupted" and a note on the
    # grounder, and the user took the next "no" for an answer over `slow`)
    extra = tmp_path / "extra.lp"
    extra.write_text("extra(1).\n")
    session = Session.open(kb)
    before = list(session.paths)
    real_asp = Session.asp
    calls = []

    def asp_cut_by_ctrl_c(self):  # (the Ctrl-C lands while the new files ground)
        if len(self.paths) > len(before) and not calls:
            calls.append(1)
            raise KeyboardInterrupt
        return real_asp(self)

    monkeypatch.setattr(Session, "asp", asp_cut_by_ctrl_c)
    _, out, err = run_lines(session, f":load {extra}\nextra(1).\n:load {extra}\nextra(1).\n")
    assert error_lines(err)[0] == (f"interrupted: {extra} was not loaded, the session is "
                                   f"unchanged (`:load {extra}` again to load it)")
    assert calls == [1]
    # the query after the cut load does not see the file, the one after the second does
    answers = [line for line in out.splitlines() if line in ("yes", "no")]
    assert answers == ["no", "yes"], out
    assert len(session.paths) == len(before) + 1  # (loaded once, by the second :load)


def test_marginal_conditions_cut_short_and_attributes_without_arguments(kb: Path) -> None:
    # (QA 20: `:marginal coin | do(` said "found `)`", a bracket the user did not
    # type; `P(side=up)` of an attribute with arguments gave no hint)
    (kb / "coin.plog").write_text(PLOG + "hands = {left, right}.\nside : hands -> coins.\n"
                                  "[s] random(side(H)).\n")
    _, _, err = run_lines(Session.open(kb), ":marginal coin | do(\n:marginal coin | do(coin\n"
                          ":marginal coin | do(coin)\nP(side=heads)\n:marginal side\n")
    assert error_lines(err) == [
        "error: cannot read the conditions `do(`: expected an attribute name, found the "
        "end of the conditions",
        "error: cannot read the conditions `do(coin`: expected `=` or `!=`, found the end "
        "of the conditions",
        "error: cannot read the conditions `do(coin)`: expected `=` or `!=`, found `)`",
        "<query>:1:3: error: unknown attribute `side`. `side` takes arguments: "
        "`side(left)`, `side(right)`",
        "error: unknown attribute `side`. `side` takes arguments: `side(left)`, `side(right)`",
    ]


def test_an_error_whose_first_line_ends_in_a_colon_keeps_its_next_line(kb: Path) -> None:
    # (QA 20: clingo's "unsafe variables in:" was the whole line, the rule cut off)
    (kb / "unsafe.lp").write_text("b(X) :- .\n")
    _, _, err = run_lines(Session.open(kb), "item(X)\n")
    assert error_lines(err)[-1] == f"{kb / 'unsafe.lp'}:1:1-10: error: unsafe variables in: b(X) :- ."  # as written


def test_an_unknown_command_and_an_empty_entity_list_say_what_to_do(tmp_path: Path) -> None:
    # QA 21: `:bogus` said only "unknown command" (the REPL prints an error's
    # first line, so the hint was never seen), and `:entities` on a KB without
    # sorts printed an empty table's header
    (tmp_path / "model.lp").write_text("door(left; right).\n")
    status, out, err = run_lines(Session.open(tmp_path), ":bogus\n:entites\n:entities\n")
    assert status == 0
    assert error_lines(err) == [
        "error: unknown command `:bogus`; `:help` lists the commands",
        "error: unknown command `:entites`; Did you mean `:entities`?",
    ]
    assert "(no sorts: the session's files declare none" in out


def test_an_error_shows_its_hint_on_the_next_line(kb: Path) -> None:
    # QA 21: the REPL printed an error's first line only, so a did-you-mean or
    # a fix was seen only by those who knew :why
    status, out, err = run_lines(Session.open(kb), ":add itme cake\n")
    assert status == 0
    assert err.splitlines() == ["error: unknown sort `itme`", "  hint: Did you mean `item`?"]
