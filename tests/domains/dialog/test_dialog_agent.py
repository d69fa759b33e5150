"""Tests for domains.dialog.agent (the dialog loop) and `kbsdm dialog` (a terminal)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from domains.dialog.agent import question, report_sentence, run_dialog
from engine.compile import compile_kb
from engine.errors import EngineError
from planners.dialog import DualTrackManager

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture()
def kb(tmp_path: Path) -> Path:
    root = tmp_path / "dialog"
    shutil.copytree(
        REPO / "kb" / "dialog", root, ignore=shutil.ignore_patterns("learned.lp")
    )
    return root


def scripted_policy(model, b) -> int:
    """A transparent stand-in for the planner (independent of solver quality).

    Confirm the most likely item until it is above 0.9, then the recipients
    round-robin (least confirmed first) until one is above 0.9, then report.
    """
    items, recipients = b.marginal("item"), b.marginal("recipient")
    top_item = max(items, key=items.get)
    top_recipient = max(recipients, key=recipients.get)
    if items[top_item] < 0.9:
        return model.actions.index(f"confirm(item,{top_item})")
    if recipients[top_recipient] < 0.9:
        scripted_policy.count += 1
        names = list(recipients)
        return model.actions.index(
            f"confirm(recipient,{names[scripted_policy.count % len(names)]})"
        )
    return model.actions.index(f"report(delivery,{top_item},{top_recipient})")


class Person:
    """Wants coffee for Nate (whom the KB does not know); answers truthfully."""

    def __init__(self) -> None:
        self.heard: list[str] = []

    def __call__(self, prompt: str) -> str:
        self.heard.append(prompt)
        if prompt == "How can I help you?" or "whole request" in prompt:
            return "could you bring some coffee to nate"
        if prompt.startswith("So the recipient's name is"):
            return "yes"  # the agent's check before it writes a new name
        if "name" in prompt:
            return "@@@" if self.heard.count(prompt) == 1 else "his name is Nate"
        if prompt.startswith("Is the item"):
            return "yes" if "coffee" in prompt else "no"
        if prompt.startswith("Is this delivery for"):
            return "yes, it is for nate" if "nate" in prompt else "no"
        if prompt == "Is the recipient someone I don't know?":
            return "yes"  # the knowledge track's check: Nate is unknown
        return "coffee for nate"


def test_dialog_learns_nate_and_completes(kb: Path) -> None:
    scripted_policy.count = 0
    person, said = Person(), []
    manager = DualTrackManager(kb, policy=scripted_policy)
    outcome = run_dialog(manager, person, said.append, np.random.default_rng(0))
    assert outcome.report == "report(delivery,coffee,nate)"
    assert outcome.learned == [("recipient", "nate")]
    assert person.heard[0] == "How can I help you?"
    # The name is asked once, the nonsense answer is asked again.
    assert any("What is the recipient's name?" in p for p in person.heard)
    assert any("(up to 3 words)" in p for p in person.heard)
    assert said[-1] == "I will deliver coffee to nate."
    assert "Thanks, I will remember nate." in said
    assert (kb / "learned.lp").read_text().endswith("recipient(nate).\n")
    assert "nate" in compile_kb(kb).states.factor("recipient").values


def test_user_leaving_ends_the_dialog(kb: Path) -> None:
    manager = DualTrackManager(kb, policy=scripted_policy)
    outcome = run_dialog(
        manager, lambda prompt: None, lambda text: None, np.random.default_rng(0)
    )
    assert outcome.report is None and outcome.turns == 0 and outcome.learned == []


def test_sentences() -> None:
    assert question("ask(recipient)") == "Who should I deliver it to?"
    assert question("confirm(item,phone)") == "Is the item phone?"
    assert (
        question("confirm(recipient,unknown)")
        == "Is the recipient someone I don't know?"
    )
    assert question("confirm(item,unknown)") == "Is the item something I don't know?"
    assert (
        report_sentence("report(delivery,phone,erin)")
        == "I will deliver phone to erin."
    )


# ------------------------------------------------------------ the terminal
def answer(prompt: str) -> str:
    """A person who wants coffee for Nate, for any question the robot asks."""
    if "help you" in prompt or "whole request" in prompt:
        return "please bring coffee to nate"
    if prompt.startswith("So the recipient's name is"):
        return "yes"  # the check before a new name is written
    if "name" in prompt:
        return "Nate"
    if "someone I don't know" in prompt:
        return "yes"  # the knowledge track's check: Nate is unknown
    if "Is the item" in prompt:  # also "Is the item something I don't know?"
        return "yes" if "coffee" in prompt else "no"
    if "Is this delivery for" in prompt:
        return "yes" if "nate" in prompt else "no"
    if "deliver it to" in prompt:
        return "nate"
    return "coffee"


def test_kbsdm_dialog_in_a_terminal(kb: Path, tmp_path: Path) -> None:
    """Driven through a pseudo-terminal: nonsense, an unknown name, a report.

    The KB copy makes the run independent of the planner: h = 0 (the robot
    asks for the whole request every turn) and Delta = 0 (fluctuation_offset
    10), so the first entropy fluctuation -- the random recipient heard for
    the unknown word "nate" -- triggers augmentation; the dialog ends at the
    turn limit with the most likely request.
    """
    import pexpect  # (a dev dependency: a broken install fails, not skips)
    manager_lp = kb / "manager.lp"
    text = manager_lp.read_text()
    text = text.replace("fluctuation_offset(0).", "fluctuation_offset(10).")
    text = text.replace(
        'reword_entropy("-0.00104921", "0.0916123", "1.21017").',
        'reword_entropy("0", "0", "0").',
    )
    manager_lp.write_text(text)
    env = {**os.environ, "TERM": "dumb", "PYTHONPATH": str(REPO)}
    child = pexpect.spawn(
        sys.executable,
        [
            "-m",
            "engine",
            "dialog",
            str(kb),
            "--max-turns",
            "8",
            "--planner",
            "pomcp",  # never consulted here (h = 0): no solve before the greeting
        ],
        env=env,
        encoding="utf-8",
        timeout=30,
        cwd=str(tmp_path),
    )
    transcript: list[str] = []
    try:
        child.expect(r"Robot: How can I help you\?\r\n> ")
        child.sendline("@@ 42 !!")  # nonsense: noise, no crash
        asked_name = False
        while True:
            index = child.expect(
                [r"Robot: ([^\r\n]*)\r\n> ", r"Robot: (I will [^\r\n]*)\r\n"]
            )
            prompt = child.match.group(1)
            transcript.append(prompt)
            if index == 1:
                break
            if "name" in prompt and not asked_name:
                asked_name = True
                child.sendline("")  # an empty answer first: asked again
                continue
            child.sendline(answer(prompt))
        child.expect(pexpect.EOF)
    finally:
        child.close()
    assert child.exitstatus == 0, child.before
    assert "Traceback" not in (child.before or "")
    assert asked_name, transcript
    # Delta = 0: the first fluctuation starts the knowledge track's check,
    # and two "yes" answers (b+: 0.2 -> 0.5 -> 0.8 > tau_b) ask for the name.
    assert "Is the recipient someone I don't know?" in transcript
    assert any("(up to 3 words)" in p for p in transcript)
    assert "So the recipient's name is nate? (yes/no)" in transcript
    assert transcript[-1] == "I will deliver coffee to nate."
    assert "recipient(nate)." in (kb / "learned.lp").read_text()
    # A later run knows Nate: the KB loads and the model has him.
    assert "nate" in compile_kb(kb).states.factor("recipient").values


def test_kbsdm_dialog_warns_when_the_kb_cannot_learn(kb: Path, monkeypatch, capsys) -> None:
    # every learned name is written before the dialog goes on, so a read-only
    # folder would stop a learning dialog: the user is told at the start
    # (root ignores chmod, so the folder's access is refused by os.access)
    from engine.cli import main

    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **kw: False if Path(p) == kb and mode == os.W_OK
                        else real_access(p, mode, **kw))

    def leave(prompt: str = "") -> str:
        raise EOFError

    monkeypatch.setattr("builtins.input", leave)
    assert main(["dialog", str(kb), "--planner", "pomcp"]) == 0
    err = capsys.readouterr().err
    assert f"warning: {kb} is read-only" in err
    monkeypatch.setattr(os, "access", real_access)
    assert main(["dialog", str(kb), "--planner", "pomcp"]) == 0
    assert "read-only" not in capsys.readouterr().err


class Scripted(Person):
    """Person, with the answers to the name questions and to their checks given in
    order (then its own)."""

    def __init__(self, names: list[str], confirms: list[str]) -> None:
        super().__init__()
        self.names, self.confirms = list(names), list(confirms)

    def __call__(self, prompt: str) -> str:
        checking = prompt.startswith("So the recipient's name is") or prompt == "Please answer yes or no."
        if checking and self.confirms:
            self.heard.append(prompt)
            return self.confirms.pop(0)
        if "name" in prompt and not checking and self.names:
            self.heard.append(prompt)
            return self.names.pop(0)
        return Person.__call__(self, prompt)


def test_a_new_name_is_confirmed_before_it_is_written_and_accents_fold(kb: Path) -> None:
    # (before: "I don't know" was learned as `know`, "José" as `jos`, and the
    # reserved `unknown` was asked for again without a reason)
    scripted_policy.count = 0
    # (and then "I don't know" was proposed as `know`: now it is no name)
    person = Scripted(["I don't know", "unknown", "José"], ["yes"])
    said: list[str] = []
    manager = DualTrackManager(kb, policy=scripted_policy)
    run_dialog(manager, person, said.append, np.random.default_rng(0))
    assert "Sorry, you said you do not know it." in said
    assert not any("is know?" in p for p in person.heard)
    assert any(s.startswith("Sorry, I cannot use unknown as a name: `unknown` is reserved")
               for s in said)
    assert "So the recipient's name is jose? (yes/no)" in person.heard  # then "yes"
    assert "Thanks, I will remember jose." in said
    learned = (kb / "learned.lp").read_text()
    assert "recipient(jose)." in learned and "recipient(know)" not in learned


def test_a_kb_that_cannot_be_written_ends_the_dialog_with_its_error(kb: Path) -> None:
    # (before: the error was swallowed and the name asked for again, for ever)
    (kb / "learned.lp").write_text("recipient(zed).\n")  # not a file kbsdm wrote
    scripted_policy.count = 0
    person = Scripted(["dennis"] * 5, ["yes"] * 5)
    manager = DualTrackManager(kb, policy=scripted_policy)
    with pytest.raises(EngineError, match="learned.lp"):
        run_dialog(manager, person, lambda _: None, np.random.default_rng(0))
    assert sum("name" in p and "So the" not in p for p in person.heard) == 1  # asked once
    assert (kb / "learned.lp").read_text() == "recipient(zed).\n"


def test_piped_dialog_reads_on_past_bytes_that_are_not_utf8(kb: Path) -> None:
    # With a strict UTF-8 stdin, one bad byte raised inside the stream's buffer and
    # every later line of a piped input was lost (the dialog said Goodbye at once).
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONIOENCODING": "utf-8:strict"}
    done = subprocess.run(
        [sys.executable, "-m", "engine", "dialog", str(kb), "--planner", "pomcp",
         "--max-turns", "5"],
        input=b"hello \xff there\nno\nno\nno\nno\nno\n", capture_output=True, env=env,
        timeout=120, check=False,
    )
    assert done.returncode == 0, done.stderr.decode(errors="replace")
    out = done.stdout.decode()
    # the greeting, then one question per line read (five turns in all)
    assert out.count("Robot: ") - out.count("Robot: Goodbye") >= 5, out


def test_a_name_that_cannot_be_used_gets_its_reason_and_three_tries(kb: Path) -> None:
    # (before: "coffee", "the" and "yes" were asked again with no reason, and the
    # name question repeated until the person left)
    scripted_policy.count = 0
    person = Scripted(["coffee", "the", "yes", "nate"], ["yes"])
    said: list[str] = []
    manager = DualTrackManager(kb, policy=scripted_policy)
    outcome = run_dialog(manager, person, said.append, np.random.default_rng(0))
    assert "Sorry, coffee is already an item." in said
    assert "Sorry, the is not a name: a filler word the robot reads past." in said
    assert "Sorry, yes is not a name: a word the robot reads as the answer yes." in said
    # three answers without a usable name: the robot gives up, politely, no report
    asked = [p for p in person.heard if "name" in p and not p.startswith("So the")]
    assert asked == ["I don't think I know this person. What is the recipient's name?"] + [
        "What is the recipient's name (up to 3 words)?"] * 2
    assert said[-1] == ("Sorry, I could not get the recipient's name, so I cannot do this "
                        "request now; please ask me again with a name I can use.")
    assert outcome.report is None and outcome.unnamed == "recipient"
    assert outcome.learned == [] and not (kb / "learned.lp").exists()


def test_kbsdm_dialog_refuses_a_hand_written_learned_file_before_the_first_question(
        kb: Path, monkeypatch, capsys) -> None:
    # (before: the whole dialog ran, then the learning step died with this error
    # and the request was never reported)
    from engine.cli import main

    (kb / "learned.lp").write_text("% my own list\nrecipient(zed).\n")
    asked: list[str] = []

    def leave(prompt: str = "") -> str:
        asked.append(prompt)
        raise EOFError

    monkeypatch.setattr("builtins.input", leave)
    assert main(["dialog", str(kb), "--planner", "pomcp"]) == 1
    out, err = capsys.readouterr()
    assert asked == [] and "Robot:" not in out
    assert err.startswith(f"{kb / 'learned.lp'}:1: error: this file was not written by "
                          "kbsdm's entity editor; refusing to rewrite it")
    assert "the dialog writes each name it learns to this file" in err
    assert "hint: move that file's knowledge to another .lp file" in err
    assert (kb / "learned.lp").read_text() == "% my own list\nrecipient(zed).\n"
    # a file kbsdm wrote is fine
    (kb / "learned.lp").unlink()
    from engine.kb_edit import add_entity

    add_entity(kb, "recipient", "zed")
    assert main(["dialog", str(kb), "--planner", "pomcp"]) == 0
    assert len(asked) == 1


def test_kbsdm_dialog_names_a_learned_file_that_is_a_folder(kb: Path, monkeypatch,
                                                           capsys) -> None:
    # (QA 20: "error: cannot read the file: Is a directory", no path, and a hint
    # about moving the file's knowledge)
    from engine.cli import main

    (kb / "learned.lp").mkdir()
    monkeypatch.setattr("builtins.input", lambda prompt="": (_ for _ in ()).throw(EOFError))
    assert main(["dialog", str(kb), "--planner", "pomcp"]) == 1
    err = capsys.readouterr().err
    assert err.splitlines()[0] == (f"error: {kb / 'learned.lp'} is a folder: the dialog writes "
                                   "each name it learns to a file of that name")
    assert "hint: rename or remove the folder" in err


def test_kbsdm_dialog_solves_on_the_work_clock_same_seed_same_policy(
        kb: Path, tmp_path: Path, monkeypatch) -> None:
    # (before: SARSOP ran on the wall clock, so `--seed 3` solved another policy
    # each run and the dialog was not reproduced)
    from engine.cli import main

    def leave(prompt: str = "") -> str:
        raise EOFError  # the policy is solved before the first question

    monkeypatch.setattr("builtins.input", leave)
    kept = []
    for run in ("a", "b"):
        folder = tmp_path / run
        argv = ["dialog", str(kb), "--seed", "3", "--timeout", "0.5", "--policy-dir", str(folder)]
        assert main(argv) == 0
        (policy,) = folder.iterdir()
        assert policy.name.startswith("sarsop-work-")
        kept.append(policy.read_bytes())
    assert kept[0] == kept[1]


@pytest.mark.parametrize("argv, message", [
    (["--planner", "pomcp", "--depth", "3"], "--depth is read by --planner lookahead only"),
    (["--simulations", "50"], "--simulations is read by --planner pomcp only"),
    (["--planner", "lookahead", "--timeout", "2"], "--timeout is read by --planner sarsop only"),
])
def test_kbsdm_dialog_refuses_options_its_planner_does_not_read(kb: Path, argv, message, capsys) -> None:
    # (they were accepted and did nothing)
    from engine.cli import main

    with pytest.raises(SystemExit) as info:
        main(["dialog", str(kb), *argv])
    assert info.value.code == 2 and message in capsys.readouterr().err


def test_the_documented_coffee_for_alice_dialog(kb: Path) -> None:
    """docs/experiments/dialog.md section 5, the shipped KB with the lookahead
    planner: two wh-questions, the four checks of knowledge_confirmation(report)
    (kb/dialog/manager.lp) answered "no", then the report (QA 4: the page said
    the report came right after the two questions, which it no longer does)."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    done = subprocess.run(
        [sys.executable, "-m", "engine", "dialog", str(kb), "--planner", "lookahead"],
        input="bring coffee to alice\ncoffee\nalice\nno\nno\nno\nno\n", text=True,
        capture_output=True, env=env, timeout=300, check=False,
    )
    assert done.returncode == 0, done.stderr
    said = [line.split("Robot: ", 1)[1] for line in done.stdout.splitlines()
            if "Robot: " in line]
    assert said == [
        "How can I help you?", "What should I deliver?", "Who should I deliver it to?",
        "Is the recipient someone I don't know?", "Is the item something I don't know?",
        "Is the recipient someone I don't know?", "Is the item something I don't know?",
        "I will deliver coffee to alice.",
    ]
