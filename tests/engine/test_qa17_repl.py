"""QA 17 findings on the query session, `kbsdm query` and the REPL: what an
answer means with several answer sets (finding 4), `:load` of a path with a
space (10), near-miss query forms (11), warnings printed as they are raised
(12).

Expected answers are worked out by hand in the comments.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import pytest

from engine.cli import main
from engine.errors import EngineWarning, KBSyntaxError, UnknownName
from engine.repl import Session, run_repl

# Answer sets {a, c} and {b, c}: c is in every one, a and b in some.
CHOICE = "{ a; b } = 1.\nc.\n"
# P(coin=heads) = 3/10 (no evidence).
PLOG = """\
coins = {heads, tails}.
coin : coins.
[r] random(coin).
[r] pr(coin = heads) = 3/10.
"""


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def repl(session: Session, text: str) -> tuple[str, str]:
    out, err = io.StringIO(), io.StringIO()
    status = run_repl(session, stdin=io.StringIO(text), stdout=out, stderr=err,
                      interactive=False)
    assert status == 0
    return out.getvalue(), err.getvalue()


@pytest.fixture()
def choice(tmp_path: Path) -> Path:
    root = tmp_path / "choice"
    root.mkdir()
    (root / "a.lp").write_text(CHOICE)
    return root


@pytest.fixture()
def coins(tmp_path: Path) -> Path:
    root = tmp_path / "coins"
    root.mkdir()
    (root / "coin.plog").write_text(PLOG)
    (root / "a.lp").write_text("c.\n")
    return root


# ------------------------------------------- finding 4: several answer sets
def test_answers_say_how_they_read_with_several_answer_sets(choice: Path) -> None:
    session = Session.open(choice)
    no = session.ask("a")
    assert no.render() == "no"
    assert no.note() == ("not true in every answer set; there are several answer sets: "
                         "`--mode brave` asks for some")
    # `not a` is no either: a holds in one answer set, not in the other
    assert session.ask("not a").render() == "no"
    assert session.ask("c").note() == "true in every answer set; there are several answer sets"
    brave = session.ask("a", mode="brave")
    assert (brave.render(), brave.note()) == (
        "yes", "true in some answer set; there are several answer sets")
    assert session.ask("c, a", mode="brave").render() == "yes"
    assert session.ask("a, b", mode="brave").note() == "true in no answer set"


def test_one_answer_set_has_no_note(tmp_path: Path) -> None:
    (tmp_path / "a.lp").write_text("item(coffee). item(tea).\n")
    session = Session.open(tmp_path / "a.lp")
    assert session.ask("item(X)").note() is None
    assert session.ask("item(cake)").note() is None


def test_optimal_answer_sets_are_named(tmp_path: Path) -> None:
    # {a}: cost 1, {b}: cost 1, {a,b}: cost 2 (own tuples): two optimal ones
    (tmp_path / "a.lp").write_text("{ a; b }. :- not a, not b. :~ a. [1,a] :~ b. [1,b]\n")
    answer = Session.open(tmp_path / "a.lp").ask("a")
    assert answer.render() == "no"
    assert answer.note().startswith("not true in every optimal answer set; "
                                    "there are several optimal answer sets")


def test_several_is_found_again_after_an_external_changes(tmp_path: Path) -> None:
    # e false: one answer set {}; e true: {e} and {e, b}
    (tmp_path / "a.lp").write_text("#external e.\n{ b } :- e.\n")
    session = Session.open(tmp_path / "a.lp")
    assert session.ask("not b").note() is None
    session.assert_fact("e")
    assert session.ask("not b").render() == "no"
    assert session.ask("not b").note() is not None


def test_cli_prints_the_note_on_stderr(choice: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "query", str(choice), "a")
    assert (status, out) == (0, "no\n")
    assert err == ("note: not true in every answer set; there are several answer sets: "
                   "`--mode brave` asks for some\n")
    status, out, err = run(capsys, "query", str(choice), "a", "--json")
    assert '"holds": false' in out and err.startswith("note: ")


def test_batch_says_it_once(choice: Path, tmp_path: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    batch = tmp_path / "q.txt"
    batch.write_text("a\nb\nc\n")
    status, out, err = run(capsys, "query", str(choice), "--batch", str(batch))
    assert status == 0
    assert out == "?- a\nno\n?- b\nno\n?- c\nyes\n"
    assert err == (f"{batch}:1: note: there are several answer sets: an answer is one true "
                   "in every one of them (`no`: not true in every one; `--mode brave` asks "
                   "for some)\n")


def test_repl_prints_the_note_with_its_mode_command(choice: Path) -> None:
    out, err = repl(Session.open(choice), "a\n:mode brave\na\n")
    assert out == "no\nmode brave\nyes\n"
    assert err.splitlines() == [
        "note: not true in every answer set; there are several answer sets: "
        "`:mode brave` asks for some",
        "note: true in some answer set; there are several answer sets",
    ]


# ---------------------------------------------- finding 10: :load with spaces
@pytest.fixture()
def plain(tmp_path: Path) -> Path:
    root = tmp_path / "plain"
    root.mkdir()
    (root / "a.lp").write_text("c.\n")
    return root


@pytest.mark.parametrize("typed", ["{p}", '"{p}"', "'{p}'", "{escaped}"])
def test_load_a_path_with_a_space(tmp_path: Path, plain: Path, typed: str) -> None:
    folder = tmp_path / "sp ace"
    folder.mkdir()
    (folder / "b.lp").write_text("extra(1).\n")
    path = str(folder / "b.lp")
    line = typed.format(p=path, escaped=path.replace(" ", "\\ "))
    out, err = repl(Session.open(plain), f":load {line}\nextra(1)\n")
    assert err == ""
    assert out == f"loaded {path} (2 files in the session)\nyes\n"


@pytest.mark.parametrize(("typed", "message"), [
    ('"no/such file.lp', "error: cannot read `\"no/such file.lp` as a path: no closing quotation"),
    ("no such.lp", "error: no file or folder `no such.lp`, and it is 2 words, not one quoted path"),
    ('"no such.lp"', "no such.lp: error: no such knowledge file or folder"),
])
def test_load_errors(plain: Path, typed: str, message: str) -> None:
    out, err = repl(Session.open(plain), f":load {typed}\nc\n")
    assert err.splitlines()[0] == message
    assert out == "yes\n"  # (the session goes on)


# -------------------------------------------- finding 11: near-miss queries
def test_probability_query_after_the_prompt_sign(coins: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    answer = Session.open(coins).ask("?- P(coin=heads).")
    assert answer.probability == pytest.approx(0.3)
    status, out, _ = run(capsys, "query", str(coins), "?- P(coin=heads).")
    assert (status, out) == (0, "P(coin=heads) = 0.300000\n")
    # an error keeps the columns as typed: `tails2` starts at column 16
    with pytest.raises(UnknownName, match=r"<query>:1:16"):
        Session.open(coins).ask("  ?-  P(coin = tails2)")


def test_lowercase_p_gets_a_did_you_mean(coins: Path) -> None:
    with pytest.raises(KBSyntaxError) as caught:
        Session.open(coins).ask("p(coin=heads)")
    assert caught.value.message.endswith("(did you mean `P(`?)")
    assert "capital P" in caught.value.hint
    # a real ASP syntax error is left alone
    with pytest.raises(KBSyntaxError) as caught:
        Session.open(coins).ask("q(X")
    assert "did you mean" not in caught.value.message


def test_marginal_with_a_trailing_comment(coins: Path) -> None:
    out, err = repl(Session.open(coins), ":marginal coin % the coin\n")
    assert err == ""
    assert out.split() == ["value", "probability", "-----", "-----------",
                           "heads", "0.300000", "tails", "0.700000"]


# -------------------------------- finding 12: warnings before the long wait
def _warn_then_check(seen: list[str], read_stderr) -> None:  # noqa: ANN001
    warnings.warn("x.plog:1:1: warning: this may take long", EngineWarning, stacklevel=2)
    seen.append(read_stderr())  # what the user sees while the work goes on


def test_query_prints_a_warning_as_it_is_raised(
    coins: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    seen: list[str] = []
    real_ask = Session.ask

    def ask(self: Session, text: str, **kwargs):  # noqa: ANN202
        _warn_then_check(seen, lambda: capsys.readouterr().err)
        return real_ask(self, text, **kwargs)

    monkeypatch.setattr(Session, "ask", ask)
    assert main(["query", str(coins), "P(coin=heads)"]) == 0
    assert seen == ["x.plog:1:1: warning: this may take long\n"]
    assert capsys.readouterr().out == "P(coin=heads) = 0.300000\n"


def test_repl_prints_a_warning_as_it_is_raised(coins: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[str] = []
    err = io.StringIO()
    real_ask = Session.ask

    def ask(self: Session, text: str, **kwargs):  # noqa: ANN202
        _warn_then_check(seen, err.getvalue)
        return real_ask(self, text, **kwargs)

    monkeypatch.setattr(Session, "ask", ask)
    out = io.StringIO()
    run_repl(Session.open(coins), stdin=io.StringIO("P(coin=heads)\n"), stdout=out,
             stderr=err, interactive=False)
    assert seen == ["x.plog:1:1: warning: this may take long\n"]
    assert out.getvalue() == "P(coin=heads) = 0.300000\n"
