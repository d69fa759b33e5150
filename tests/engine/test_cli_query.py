"""Tests for the `kbsdm query` and `kbsdm kb` commands (through engine.cli.main
and, for the exit codes, through real `python -m engine` processes)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from engine.cli import main

REPO = Path(__file__).resolve().parents[2]

ENTITIES = """\
sort(item).
sort(recipient).
item(coffee). item(tea).
recipient(alice).
word(java, item, coffee).
"""

# P(coin=heads) = 3/10; P(light=red | heads) = 9/10, P(light=red | tails) = 2/10.
PLOG = """\
coins = {heads, tails}.
colours = {red, blue}.
coin : coins.
light : colours.
[r] random(coin).
[r] pr(coin = heads) = 3/10.
[l] random(light).
[l] pr(light = red | coin = heads) = 9/10.
[l] pr(light = red | coin = tails) = 2/10.
"""
# Bayes by hand: P(heads | red) = .3*.9 / (.3*.9 + .7*.2) = .27/.41.
HEADS_GIVEN_RED = 0.27 / 0.41


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    root = tmp_path / "kb"
    root.mkdir()
    (root / "entities.lp").write_text(ENTITIES)
    return root


@pytest.fixture()
def pkb(kb: Path) -> Path:
    import engine.plog  # noqa: F401  (first-party: a broken import fails, not skips)
    (kb / "coin.plog").write_text(PLOG)
    return kb


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


# -------------------------------------------------------------- ASP queries
def test_asp_query_table(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = run(capsys, "query", str(kb), "item(X)")
    assert (status, err) == (0, "")
    assert out == "X\n------\ncoffee\ntea\n(2 answers)\n"


def test_asp_query_json(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "query", str(kb), "word(W, S, E)", "--json")
    assert status == 0
    assert json.loads(out) == {
        "query": "word(W, S, E)",
        "kind": "asp",
        "mode": "cautious",
        "holds": True,
        "answers": [{"W": "java", "S": "item", "E": "coffee"}],
    }
    status, out, _ = run(capsys, "query", str(kb), "item(cake)", "--json")
    assert json.loads(out)["holds"] is False and json.loads(out)["answers"] == []


def test_ground_query_yes_no(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "query", str(kb), "item(coffee).") == (0, "yes\n", "")
    assert run(capsys, "query", str(kb), "item(cake)") == (0, "no\n", "")


def test_brave_mode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "c.lp").write_text("{ a; b } = 1.\n")
    assert run(capsys, "query", str(tmp_path), "a")[1] == "no\n"
    assert run(capsys, "query", str(tmp_path), "a", "--mode", "brave")[1] == "yes\n"


def test_shipped_kb_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(capsys, "query", "dialog", "recipient(alice)")
    assert (status, out) == (0, "yes\n")


# ------------------------------------------------------- error golden lines
@pytest.mark.parametrize(
    ("case", "first_line"),
    [
        (
            "asp_missing_period.lp",
            "tests/kb/cases/asp_missing_period.lp:5:1-10: error: syntax error, unexpected <IDENTIFIER>",
        ),
        (
            "asp_unsafe_variable.lp",
            "tests/kb/cases/asp_unsafe_variable.lp:4:1-25: error: unsafe variables in:",
        ),
        (
            "asp_script_block.lp",
            "tests/kb/cases/asp_script_block.lp:4:1: error: #script blocks are not allowed in knowledge files",
        ),
    ],
    ids=["missing-period", "unsafe-variable", "script-block"],
)
def test_kb_errors_exit_1_with_location(
    case: str,
    first_line: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(REPO)
    status, out, err = run(capsys, "query", f"tests/kb/cases/{case}", "item(X)")
    assert status == 1 and out == ""
    assert err.splitlines()[0] == first_line
    assert "parsing failed" not in err


def test_script_block_runs_only_when_allowed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "s.lp").write_text(
        "#script (python)\nimport clingo\ndef answer():\n    return clingo.Number(42)\n#end.\n"
        "n(@answer()).\n"
    )
    status, _, err = run(capsys, "query", str(tmp_path), "n(X)")
    assert status == 1 and "--allow-scripts" in err
    status, out, _ = run(capsys, "query", str(tmp_path), "n(X)", "--allow-scripts")
    assert (status, out) == (0, "X\n--\n42\n(1 answer)\n")


def test_bad_query_exit_1(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "query", str(kb), "item(X), not word(Y, Z, X)")
    assert status == 1
    assert err.splitlines()[0] == "<query>:1:1-27: error: unsafe variables in:"


def test_missing_kb_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "query", str(tmp_path / "nokb"), "item(X)")
    assert status == 1
    assert err == f"{tmp_path / 'nokb'}: error: no such knowledge file or folder\n"
    status, _, err = run(capsys, "query", "dialgo", "item(X)")
    assert status == 1 and "hint: Did you mean `dialog`?" in err


def test_usage_errors_exit_2(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["query", str(kb)])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["query", str(kb), "item(X)", "--mode", "sometimes"])
    assert info.value.code == 2
    capsys.readouterr()


# --------------------------------------------------------- probabilistic
def test_probability_both_forms(pkb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, out, _ = run(
        capsys, "query", str(pkb), "P(coin=heads | light=red)", "--json"
    )
    assert status == 0
    answer = json.loads(out)
    assert (
        answer["kind"] == "probability"
        and answer["query"] == "P(coin=heads | light=red)"
    )
    assert answer["probability"] == pytest.approx(HEADS_GIVEN_RED, abs=1e-12)
    status, out, _ = run(capsys, "query", str(pkb), "?{coin=heads} | obs(light=red).")
    assert status == 0
    assert out == f"?{{coin=heads}} | obs(light=red) = {HEADS_GIVEN_RED:.6f}\n"


def test_probability_unknown_value_exit_1(
    pkb: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, err = run(capsys, "query", str(pkb), "P(coin=head)")
    assert status == 1 and err.startswith("<query>:1:")


# ------------------------------------------------------------------ batch
def test_batch_json_lines(
    pkb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    batch = tmp_path / "queries.txt"
    batch.write_text(
        "% one query a line\n"
        "item(X)\n"
        "\n"
        "P(coin=heads | light=red)\n"
        "?{light=red}.\n"
        "item(coffee)\n"
    )
    status, out, err = run(capsys, "query", str(pkb), "--batch", str(batch), "--json")
    assert (status, err) == (0, "")
    lines = [json.loads(line) for line in out.splitlines()]
    assert [line["query"] for line in lines] == [
        "item(X)",
        "P(coin=heads | light=red)",
        "?{light=red}.",
        "item(coffee)",
    ]
    assert lines[0]["answers"] == [{"X": "coffee"}, {"X": "tea"}]
    assert lines[1]["probability"] == pytest.approx(HEADS_GIVEN_RED, abs=1e-12)
    # P(red) = .3*.9 + .7*.2 = .41 (total probability, by hand).
    assert lines[2]["probability"] == pytest.approx(0.41, abs=1e-12)
    assert lines[3]["holds"] is True


def test_batch_bad_lines_located_and_exit_1(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    batch = tmp_path / "queries.txt"
    batch.write_text("item(X)\nitem(X\nitem(tea)\n")
    status, out, err = run(capsys, "query", str(kb), "--batch", str(batch), "--json")
    assert status == 1
    assert err.splitlines() == [
        f"{batch}:2:7: error: syntax error, unexpected end of query, expecting ) or ;"
    ]
    lines = [json.loads(line) for line in out.splitlines()]
    assert lines[1] == {"query": "item(X", "error": err.splitlines()[0]}
    assert lines[2]["holds"] is True  # later lines are still answered


def test_batch_errors_keep_their_details_and_each_hint_once(
    pkb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """QA 4: a batch printed each error's first line only, so the line saying
    why the evidence is impossible (and the hint) could not be had at all."""
    batch = tmp_path / "queries.txt"
    batch.write_text("P(coin=heads | do(coin=tails), coin=heads)\n"
                     "P(coin=heads | do(coin=tails), coin=heads)\n")
    status, _, err = run(capsys, "query", str(pkb), "--batch", str(batch))
    assert status == 1
    lines = err.splitlines()
    assert lines[0] == f"{batch}:1: error: evidence has probability zero: coin=heads, do(coin=tails)"
    assert lines[1] == "  `coin` is tails in every world under do(coin=tails), so coin=heads cannot be observed"
    assert lines[2].startswith("hint: no possible world has all of it")
    assert lines[3:] == [lines[0].replace(":1:", ":2:"), lines[1]]  # the hint once


def test_batch_error_notes_are_located_in_the_batch_file(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # (review of QA 4: the notes kept `<query>:1:10-11`)
    batch = tmp_path / "queries.txt"
    batch.write_text("item(tea)\nnot item(X), not item(Y)\n")
    status, _, err = run(capsys, "query", str(kb), "--batch", str(batch))
    assert status == 1
    notes = [line for line in err.splitlines() if ": note: " in line]
    assert notes == [f"{batch}:2:10-11: note: 'X' is unsafe", f"{batch}:2:23-24: note: 'Y' is unsafe"]


def test_batch_warnings_are_located_in_the_batch_file_too(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # (before: `<query>:1:...`, while the errors of the same run named the file)
    batch = tmp_path / "queries.txt"
    batch.write_text("item(X)\n% a comment\n  nosuch(X) % a query of no rule head\n")
    status, _, err = run(capsys, "query", str(kb), "--batch", str(batch))
    assert status == 0
    assert err.splitlines() == [
        f"{batch}:3:3-12: warning: atom does not occur in any rule head: nosuch(X)"
    ]


def test_batch_text_output(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    batch = tmp_path / "q.txt"
    batch.write_text("item(X)\nitem(cake)\n")
    status, out, _ = run(capsys, "query", str(kb), "--batch", str(batch))
    assert status == 0
    assert out == "?- item(X)\nX\n------\ncoffee\ntea\n(2 answers)\n?- item(cake)\nno\n"


def test_batch_from_stdin(
    kb: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import io

    monkeypatch.setattr(sys, "stdin", io.StringIO("item(tea)\nitem(X\n"))
    status, out, err = run(capsys, "query", str(kb), "--batch", "-", "--json")
    assert status == 1
    assert json.loads(out.splitlines()[0])["holds"] is True
    assert err.startswith("<stdin>:2:7: error: syntax error, unexpected end of query")


def test_missing_batch_file(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status, _, err = run(
        capsys, "query", str(kb), "--batch", str(tmp_path / "none.txt")
    )
    assert status == 1 and "cannot read the batch file" in err


# ----------------------------------------------------------------- kb edit
def test_kb_add_list_remove(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "kb", "add", str(kb), "recipient", "dennis") == (
        0,
        f"added recipient(dennis) to {kb / 'learned.lp'}\n",
        "",
    )
    status, out, _ = run(capsys, "kb", "add", str(kb), "item", "coffee")
    assert (status, out) == (
        0,
        f"item(coffee) already exists ({kb / 'entities.lp'}:3:1); nothing changed\n",
    )
    status, out, _ = run(capsys, "kb", "list", str(kb))
    assert out == (
        "sort       entities\n"
        "---------  -------------\n"
        "item       coffee, tea\n"
        "recipient  alice, dennis\n"
    )
    status, out, _ = run(capsys, "kb", "list", str(kb), "recipient", "--json")
    assert json.loads(out) == {"recipient": ["alice", "dennis"]}
    # The new entity is knowledge like any other.
    assert run(capsys, "query", str(kb), "recipient(dennis)")[1] == "yes\n"
    assert run(capsys, "kb", "remove", str(kb), "recipient", "dennis")[0] == 0
    assert run(capsys, "query", str(kb), "recipient(dennis)")[1] == "no\n"


def test_kb_user_errors_exit_1(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status, _, err = run(capsys, "kb", "add", str(kb), "itme", "cake")
    assert status == 1 and err.splitlines()[0] == "error: unknown sort `itme`"
    assert "hint: Did you mean `item`?" in err
    status, _, err = run(capsys, "kb", "add", str(kb), "item", "Cake")
    assert (
        status == 1
        and err.splitlines()[0] == "error: `Cake` is not a valid entity name"
    )
    status, _, err = run(capsys, "kb", "remove", str(kb), "item", "coffee")
    assert status == 1
    assert (
        err.splitlines()[0]
        == f"{kb / 'entities.lp'}:3:1: error: cannot remove hand-written entity `item(coffee)`"
    )
    status, _, err = run(capsys, "kb", "list", str(kb / "entities.lp"))
    assert status == 1 and "is not a knowledge base folder" in err


def test_kb_usage_error_exit_2(kb: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["kb", "add", str(kb), "item"])
    assert info.value.code == 2
    assert main(["kb"]) == 2  # no action: help on stderr
    capsys.readouterr()


# ----------------------------------------------------- real subprocesses
def test_exit_codes_in_a_real_process(
    kb: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO)}

    def kbsdm(*argv: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "engine", *argv],
            capture_output=True,
            text=True,
            env=env,
            cwd=REPO,
            timeout=60,
        )

    ok = kbsdm("query", str(kb), "item(X)")
    assert ok.returncode == 0 and ok.stdout.endswith("(2 answers)\n")
    bad = kbsdm("query", "tests/kb/cases/asp_missing_period.lp", "item(X)")
    assert bad.returncode == 1
    assert bad.stderr.splitlines()[0] == (
        "tests/kb/cases/asp_missing_period.lp:5:1-10: error: syntax error, unexpected <IDENTIFIER>"
    )
    usage = kbsdm("query")
    assert usage.returncode == 2 and "usage:" in usage.stderr


# Reference behaviour (QA D6): a batch file or standard input that is not
# UTF-8 used to end in a UnicodeDecodeError / UnicodeEncodeError traceback;
# it is an error naming the source, line and column of the first bad byte.
def test_batch_file_not_utf8_is_located(
    kb: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    batch = tmp_path / "latin1.txt"
    batch.write_bytes(b"item(X)\nitem(caf\xe9)\n")
    status, out, err = run(capsys, "query", str(kb), "--batch", str(batch))
    assert status == 1 and out == ""
    assert err.splitlines()[0] == f"{batch}:2:9: error: invalid UTF-8 byte 0xe9"


def test_batch_stdin_not_utf8_is_located(kb: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "engine", "query", str(kb), "--batch", "-"],
        input=b"item(X)\nitem(\xe9)\n",
        capture_output=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        cwd=REPO,
        timeout=60,
    )
    assert done.returncode == 1
    assert done.stderr.decode().splitlines()[0] == "<stdin>:2:6: error: invalid UTF-8 byte 0xe9"
    assert b"Traceback" not in done.stderr


def test_query_sets_run_time_parameters_as_compile_does(capsys: pytest.CaptureFixture[str]) -> None:
    # kb/objects declares `#external param(query, P) : predicate(P).`; left free, the
    # query grounded every vector over its ten predicates (minutes; it never answered).
    assert main(["query", "objects", "factor(X)"]) == 0
    assert capsys.readouterr().out.split()[2:-2] == ["status"]
    assert main(["query", "objects", "--set", "query=blue", "--set", "query=heavy",
                 "factor(X)"]) == 0
    assert capsys.readouterr().out.split()[2:-2] == ["blue", "heavy", "status"]
    assert main(["query", "objects", "--set", "query=bleu", "factor(X)"]) == 1
    assert capsys.readouterr().err.splitlines() == [
        "error: parameter `query` cannot be `bleu`", "hint: Did you mean `blue`?"]



def test_a_folder_without_knowledge_files_is_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # (before: `kbsdm query EMPTY a` answered `no` with exit status 0, as if the KB said so)
    (tmp_path / "notes.txt").write_text("not knowledge\n")
    assert main(["query", str(tmp_path), "a"]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path} holds no knowledge files (.lp or .plog)" in err
