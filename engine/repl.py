"""Interactive reasoning over a knowledge base: a query session and the REPL.

:class:`Session` holds one knowledge base, its ASP program (grounded once,
kept alive between queries) and its compiled P-log program, plus the facts
asserted at run time.  ``kbsdm query`` answers one query (or a batch) through
a session; ``kbsdm repl`` wraps a session in a terminal loop.

Run-time facts
--------------
``:assert f(a).`` makes a ground atom true for the rest of the session, and
``:retract f(a).`` takes it back.  When the KB declares the atom
``#external`` (``#external here(X) : item(X).``) the value is switched on the
grounded program with no grounding at all; any other atom is kept as a
session fact and the program is grounded again (from the files plus the
session facts) before the next query, so the fact takes part in every rule of
the KB, which a new ``#program`` part grounded after the KB could not do.
``param(N, V)`` atoms are run-time parameters (:mod:`engine.parameters`, the
session's ``params``, ``--set N=V``): asserting one sets it and grounds again,
checked against the values the KB declares.  A state atom ``holds(F, V)`` /
``holds(S)`` of a model KB must name a declared value or special state, as
in a knowledge file: ``holds(tiger, lefft)`` is refused (unknown value, with
a did-you-mean) rather than asserted as a fact the lifted rules ground over.
Facts of the files themselves cannot be retracted (edit the file, or use
``:remove`` for generated entities).

REPL input
----------
===========================  ==================================================
``?- item(X).``              ASP query (``?-`` optional): bindings true in every
                             answer set (``:mode brave``: in some answer set;
                             optimal ones with ``#minimize``); with several
                             answer sets a ``note:`` line says how it reads
``P(a=v | b=w)``             probability from the KB's P-log files; also
                             ``?{a=v} | obs(b=w), do(c=x).`` (``?- P(...)``
                             is read as ``P(...)``)
``:assert A.`` ``:retract A.``  add / take back a run-time fact
``:facts``                   the facts asserted in this session
``:add S N`` ``:remove S N``    add / remove the entity ``S(N)`` (saved in the
                             ``learned.lp`` of the session folder declaring S)
``:entities [S]``            the entities of each sort (all session files)
``:predicates``              the predicates of the grounded program
``:load PATH`` ``:reload``      add files or a KB folder (a path with spaces as
                             typed, or quoted: ``:load "my kb"``); read all
                             files again
``:mode cautious|brave``     how ASP queries are answered
``:marginal A [| b=w]``      the distribution of a P-log attribute (a row
                             ``(no value)`` holds the mass of the worlds
                             where ``A`` has none)
``:why``                     the full diagnostic of the last error
``:help`` ``:quit``          this text; leave (Ctrl-D does too)
===========================  ==================================================

No input ends the session: a user error prints its first line, a file the
system refuses ``error: cannot read PATH: reason``, a line that is not UTF-8
an error line, and a bug ``internal error: ...`` (``kbsdm --debug repl``
prints its traceback).  ``:load`` changes the session only when the new file
set grounds.  Only a closed output (``kbsdm repl KB | head``) ends it, quietly.
A history file that cannot be used (``$KBSDM_HISTORY`` naming a folder, a
read-only home) gives one ``warning: history disabled: ...`` line and a
session without history.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shlex
import signal
import sys
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from engine.errors import EngineError, EngineWarning, KBSyntaxError, UnknownName, did_you_mean
from engine.knowledge import GENERATED_FILE, Knowledge, load_kb, resolve_kb

if TYPE_CHECKING:
    from engine.asp import AspProgram
    from engine.plog import CompiledPlog

__all__ = [
    "COMMANDS",
    "AspAnswer",
    "ProbabilityAnswer",
    "Session",
    "format_table",
    "is_probabilistic",
    "run_repl",
]

#: REPL commands (for :help and tab completion).
COMMANDS: dict[str, str] = {
    ":add": ":add SORT NAME      add an entity (saved to the KB's learned.lp)",
    ":assert": ":assert ATOM.       make a ground atom true for this session",
    ":entities": ":entities [SORT]    list the entities of each sort",
    ":facts": ":facts              the facts asserted in this session",
    ":help": ":help               this text",
    ":marginal": ":marginal ATTR [| a=v, do(b=w)]  the distribution of a P-log attribute",
    ":load": ":load PATH          add a file or a KB folder to the session",
    ":mode": ":mode cautious|brave  answer ASP queries in every / some answer set",
    ":predicates": ":predicates         the predicates of the grounded program",
    ":quit": ":quit               leave the REPL (Ctrl-D does too)",
    ":reload": ":reload             read all files again (after editing them)",
    ":remove": ":remove SORT NAME   remove an entity added by kbsdm",
    ":retract": ":retract ATOM.      take back an asserted fact",
    ":why": ":why                the full diagnostic of the last error",
}

_HELP = (
    "queries:\n"
    "  ?- item(X).         ASP query (the ?- is optional)\n"
    "  P(a=v | b=w)        probability from the P-log files; also ?{a=v} | obs(b=w).\n"
    "commands:\n" + "\n".join(f"  {text}" for text in COMMANDS.values()) + "\n"
    "Ctrl-C cancels a running query or clears the line; Ctrl-D exits."
)


@contextmanager
def printing_warnings(print_line: Callable[[str], None]) -> Iterator[None]:
    """Print every :class:`EngineWarning` raised inside, at once, with ``print_line``.

    A warning such as "random attribute x has 1500 values; ... so this may
    take long" is raised before the long computation it announces, and is
    shown then: recorded and printed after the answer, it came too late to
    be of use (QA 17 finding 12).  Other warnings go to the printer in place.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("always", EngineWarning)
        previous = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
            if issubclass(category, EngineWarning):
                print_line(str(message))
            else:
                previous(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


#: Mass below which ``:marginal`` shows no "(no value)" row (float rounding).
_NO_VALUE_TOLERANCE = 1e-9


def format_probability(p: float) -> str:
    """Six decimals (``0.300000``), or six significant digits for a probability
    so small that six decimals would show it as 0 (``1e-24``, not ``0.000000``)."""
    fixed = f"{p:.6f}"
    return f"{p:.6g}" if p != 0.0 and float(fixed) == 0.0 else fixed


def is_probabilistic(text: str) -> bool:
    """Whether a query is a P-log query (``P(...)`` or ``?{...}``)."""
    stripped = text.lstrip()
    return bool(re.match(r"P\s*\(", stripped)) or stripped.startswith("?{")


def format_table(headers: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """Rows as an aligned text table with a header rule."""
    rows = [list(map(str, r)) for r in rows]
    widths = [len(h) for h in headers]
    for row in rows:
        widths = [max(w, len(c)) for w, c in zip(widths, row, strict=True)]
    lines = [
        "  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True)).rstrip()
    ]
    lines.append("  ".join("-" * w for w in widths))
    lines += [
        "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
        for row in rows
    ]
    return "\n".join(lines)


# ----------------------------------------------------------------- answers
@dataclass(frozen=True)
class AspAnswer:
    """The answers to an ASP query: one binding per row.

    ``several``: the program has two answer sets or more (``optimal``: it
    has optimization statements, and only its optimal answer sets count).
    Then :meth:`note` says how the answer reads: cautious ``no`` is "not
    true in every answer set", not "false".  ``kbsdm query`` and the REPL
    print it on standard error as a ``note:`` line after the answer, which
    stays ``yes`` / ``no`` / a table.
    """

    query: str
    mode: str
    variables: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    several: bool = False
    optimal: bool = False

    @property
    def holds(self) -> bool:
        return bool(self.rows)

    def to_json(self) -> dict[str, Any]:
        return {
            "query": self.query,
            "kind": "asp",
            "mode": self.mode,
            "holds": self.holds,
            "answers": [dict(zip(self.variables, r, strict=True)) for r in self.rows],
        }

    def mode_note(self, brave_switch: str = "--mode brave") -> str | None:
        """:meth:`note` for every answer of the mode (a batch says it once)."""
        if not self.several:
            return None
        sets = "optimal answer sets" if self.optimal else "answer sets"
        if self.mode == "cautious":
            return (f"there are several {sets}: an answer is one true in every one of them "
                    f"(`no`: not true in every one; `{brave_switch}` asks for some)")
        return f"there are several {sets}: an answer is one true in some of them (`no`: in none)"

    def note(self, brave_switch: str = "--mode brave") -> str | None:
        """How the answer reads with several answer sets (None with one);
        ``brave_switch`` is how the user asks for brave mode."""
        if not self.several:
            return None
        sets = "optimal answer sets" if self.optimal else "answer sets"
        one = sets.replace("sets", "set")
        several = f"there are several {sets}"
        if self.mode == "cautious":
            if self.rows:
                return (f"true in every {one}; {several}" if not self.variables
                        else f"each true in every {one}; {several}")
            what = "not true" if not self.variables else "no answer true"
            return f"{what} in every {one}; {several}: `{brave_switch}` asks for some"
        if self.rows:
            return (f"true in some {one}; {several}" if not self.variables
                    else f"each true in some {one}; {several}")
        return f"true in no {one}" if not self.variables else f"no answer true in any {one}"

    def render(self) -> str:
        if not self.variables or not self.rows:
            return "yes" if self.rows else "no"
        count = len(self.rows)
        table = format_table(self.variables, self.rows)
        return f"{table}\n({count} answer{'s' if count != 1 else ''})"


@dataclass(frozen=True)
class ProbabilityAnswer:
    """The answer to a probabilistic query."""

    query: str
    probability: float

    def to_json(self) -> dict[str, Any]:
        return {
            "query": self.query,
            "kind": "probability",
            "probability": self.probability,
        }

    def render(self) -> str:
        return f"{self.query.strip().rstrip('.')} = {format_probability(self.probability)}"


Answer = AspAnswer | ProbabilityAnswer



def _refuse_empty_folder(given: str | Path, resolved: Path, hint: str) -> None:
    """Refuse a folder without any knowledge file: a session over it (``kbsdm
    query /tmp 'a'`` answered ``no``) or ``:load /proc`` would hold nothing.

    Raises
    ------
    EngineError
        ``resolved`` is a folder with no ``.lp`` or ``.plog`` file.
    """
    if resolved.is_dir() and not load_kb(resolved).files:
        raise EngineError(f"{given} holds no knowledge files (.lp or .plog)", hint=hint)

# ----------------------------------------------------------------- session
@dataclass
class Session:
    """A knowledge base opened for queries, with run-time facts.

    Parameters
    ----------
    paths
        KB folders or files (a bare shipped name such as ``dialog`` works);
        empty for a session without a KB (``:load`` adds one).
    allow_scripts
        Allow ``#script`` blocks in the ASP files.
    include_lib
        Also load the shipped vocabulary ``kb/lib``.
    mode
        ``cautious`` or ``brave``: how ASP queries are answered.
    params
        Run-time parameters, ``{"query": ["blue"]}``: the declared externals
        ``param(query, blue)`` true, every other ``param/2`` external false,
        before grounding, as ``kbsdm compile --set`` reads them
        (:mod:`engine.parameters`).  ``:assert param(N, V).`` sets one more.
    """

    paths: list[Path] = field(default_factory=list)
    allow_scripts: bool = False
    include_lib: bool = False
    mode: str = "cautious"
    params: dict[str, list[str]] = field(default_factory=dict)
    facts: list[str] = field(default_factory=list)
    externals: dict[str, bool] = field(default_factory=dict)
    _knowledge: Knowledge | None = field(default=None, repr=False)
    _asp: AspProgram | None = field(default=None, repr=False)
    _plog: CompiledPlog | None = field(default=None, repr=False)
    _words_cache: list[str] | None = field(default=None, repr=False)

    @classmethod
    def open(
        cls, paths: str | Path | Sequence[str | Path] | None, **kwargs: Any
    ) -> Session:
        """A session over ``paths`` (resolved, so missing paths fail here)."""
        items = (
            []
            if paths is None
            else [paths]
            if isinstance(paths, (str, Path))
            else list(paths)
        )
        resolved = [resolve_kb(p) for p in items]
        for given, path in zip(items, resolved, strict=True):
            _refuse_empty_folder(given, path, "give a KB folder or a .lp or .plog file")
        session = cls(resolved, **kwargs)
        session.knowledge()
        return session

    # ---------------------------------------------------------------- files
    def knowledge(self) -> Knowledge:
        """The loaded file list (recomputed after :meth:`load` / :meth:`reload`)."""
        if self._knowledge is None:
            self._knowledge = load_kb(self.paths, include_lib=self.include_lib)
        return self._knowledge

    @property
    def root(self) -> Path | None:
        """The session's first KB folder (``:add`` writes to the folder that
        declares the entity's sort).

        None when the session holds single files only: the ``learned.lp``
        beside them is no file of the session, so an entity written there
        would not be seen (``kbsdm kb add`` refuses a file the same way).
        """
        if not self.paths:
            return self.knowledge().root
        return next((p for p in self.paths if p.is_dir()), None)

    def load(self, path: str | Path) -> Knowledge:
        """Add a file or KB folder to the session, all or nothing.

        The new file set is loaded and grounded as the session would (with
        the asserted facts and externals), and its P-log files compiled when
        the new path brings some; only then does the session switch to it.
        On any error the session is unchanged, so a file with a syntax error
        cannot break every later query and ``:reload``.  A folder with no
        knowledge file (``/proc``) is refused, as it would add nothing.
        """
        resolved = resolve_kb(path)
        _refuse_empty_folder(path, resolved, "`:load` a KB folder or a .lp or .plog file")
        candidate = dataclasses.replace(
            self,
            paths=[*self.paths, resolved],
            facts=list(self.facts),
            params={k: list(v) for k, v in self.params.items()},
            externals=dict(self.externals),
            _knowledge=None,
            _asp=None,
            _plog=None,
            _words_cache=None,
        )
        knowledge = candidate.knowledge()
        seen: set[Path] = set()
        for f in knowledge.files:
            key = f.resolve()
            if key in seen:
                raise EngineError(
                    f"{f} is already in the session",
                    hint="`:reload` reads every file again",
                )
            seen.add(key)
        candidate.asp()
        old_plog = list(self._knowledge.plog_files) if self._knowledge else []
        if list(knowledge.plog_files) != old_plog:
            candidate.plog()
        self.paths = candidate.paths
        self._knowledge = knowledge
        self._asp = candidate._asp
        self._plog = candidate._plog
        self._words_cache = None
        return knowledge

    def reload(self) -> Knowledge:
        """Read all files again; asserted facts and externals are kept."""
        self._knowledge = None
        self._plog = None
        self._invalidate()
        return self.knowledge()

    def _invalidate(self) -> None:
        """Forget the grounded program (and the completion words built on it)."""
        self._asp = None
        self._words_cache = None

    # -------------------------------------------------------------- programs
    def asp(self) -> AspProgram:
        """The grounded ASP program (built on first use, then kept)."""
        if self._asp is None:
            from engine.asp import AspProgram

            program = AspProgram(
                self.knowledge().lp_files, allow_scripts=self.allow_scripts,
                parameters=self.params,
            )
            if self.facts:
                program.add("".join(f"{f}.\n" for f in self.facts), label="<asserted>")
            program.ground()
            for atom, value in self.externals.items():
                if program.is_external(atom):
                    program.assign_external(atom, value)
            self._asp = program
        return self._asp

    def plog(self) -> CompiledPlog:
        """The compiled P-log program (built on first use, then kept)."""
        if self._plog is None:
            files = self.knowledge().plog_files
            if not files:
                raise EngineError(
                    "the knowledge base has no P-log files (*.plog) "
                    "for probabilistic queries",
                    hint="load a KB with .plog files, e.g. `intention`",
                )
            from engine.plog import load_plog

            self._plog = load_plog(files).compile()
        return self._plog

    # --------------------------------------------------------------- queries
    def ask(self, text: str, *, mode: str | None = None) -> Answer:
        """Answer one query, ASP or probabilistic.

        ``?- P(a=v)`` is read as ``P(a=v)`` (the REPL's prompt is ``?-``); an
        ASP query that clingo cannot read and that looks like a probability
        (``p(wet=yes)``) gets the hint that those start with a capital ``P``.
        """
        lead = re.match(r"\s*\?-", text)
        if lead is not None and is_probabilistic(text[lead.end():]):
            text = " " * lead.end() + text[lead.end():]  # (columns as typed)
        if is_probabilistic(text):
            from engine.plog import parse_query

            query = parse_query(text)  # (its text: the user's, comments cut)
            return ProbabilityAnswer(query.text, float(self.plog().probability(query)))
        if not self.knowledge().lp_files and not self.facts:
            raise EngineError(
                "the knowledge base has no ASP files (*.lp) to query",
                hint="load one with `:load PATH`" if not self.paths else None,
            )
        mode = mode or self.mode
        program = self.asp()
        try:
            bindings = program.query(text, mode=mode)
        except KBSyntaxError as exc:
            if exc.hint is None and re.match(r"\s*(?:\?-\s*)?p\s*\(.*[=|]", text, re.DOTALL):
                # (in the message: the REPL prints the first line only)
                exc.message += " (did you mean `P(`?)"
                exc.hint = "a probability query starts with a capital P: P(a=v | b=w)"
            raise
        variables = tuple(bindings[0]) if bindings else _variables_of(program, text)
        rows = tuple(tuple(str(b[v]) for v in variables) for b in bindings)
        several, optimal = program.several_answer_sets(), program.optimizes
        return AspAnswer(text.strip(), mode, variables, rows, several, optimal)

    def marginal(self, text: str, *, no_value: bool = False) -> dict:  # type: ignore[type-arg]
        """The distribution of a P-log attribute: ``ATTR [| CONDITIONS]``.

        The conditions are read as those of ``P(ATTR=v | CONDITIONS)`` are
        (``a=v``, ``a!=v``, ``obs(...)``, ``do(...)``, attributes with
        arguments), so the two forms always agree.  With ``no_value`` the
        result has one more entry, under the key ``None``: the probability
        that the attribute has no value (from the circuit, as
        :meth:`CompiledPlog.marginal_given` gives it).
        """
        from engine.plog import parse_query

        cut = text.find("%")
        if cut >= 0 and "|" not in text[:cut]:  # (`:marginal wet % comment`)
            text = text[:cut]
        attribute, bar, condition = text.partition("|")
        name = attribute.strip()
        condition = condition.strip()
        if not name or (bar and not condition):
            # (`:marginal | x=a` named the attribute ``; `:marginal x |` was
            # read as `:marginal x`, while `P(x=a | )` is a syntax error)
            raise EngineError(f"usage: {COMMANDS[':marginal'].split('  ')[0].strip()}",
                              details=["the attribute is missing" if not name
                                       else "nothing follows `|`: give the conditions "
                                       "or leave out the `|`"])
        compiled = self.plog()
        first = compiled.values_of(name)[0]
        # (the closing bracket on a line of its own: a `% comment` cannot swallow it)
        text = f"P({name}={first}" + (f" | {condition}" if condition else "") + "\n)"
        try:
            query = parse_query(text)
            return compiled.marginal_given(name, query, no_value=no_value)
        except KBSyntaxError as exc:  # (its columns are those of the query made here: left out)
            message = exc.message
            if exc.span is not None and exc.span.line == 2:
                # (at the bracket added on the second line: the conditions ended
                # early, `do(`; "found `)`" named a bracket not typed)
                message = re.sub(r"found `\)`$", "found the end of the conditions", message)
            raise KBSyntaxError(f"cannot read the conditions `{condition}`: {message}",
                                hint="write them as in P(...): `a=v`, `a!=v`, `do(a=v)`") from None
        except UnknownName as exc:
            raise UnknownName(exc.message, hint=exc.hint) from None

    # ------------------------------------------------------------- run time
    def assert_fact(self, text: str) -> str:
        """Make a ground atom true; return how (``external``, ``parameter`` or ``fact``)."""
        from engine.asp import parse_atom

        symbol = parse_atom(text)
        atom = str(symbol)
        parameter = _parameter(symbol)
        if parameter is not None:
            name, value = parameter
            values = self.params.setdefault(name, [])
            if value not in values:
                values.append(value)
                self._invalidate()  # ground again with it (checked against the declared values)
                try:
                    self.asp()
                except EngineError:
                    values.remove(value)
                    if not values:
                        del self.params[name]
                    self._invalidate()
                    raise
            return "parameter"
        program = self.asp()
        if program.is_external(atom):
            program.assign_external(atom, True)
            self.externals[atom] = True
            return "external"
        _check_state_atom(program, symbol)
        if atom not in self.facts:
            self.facts.append(atom)
            self._invalidate()  # ground again with the new fact
            try:
                self.asp()
            except EngineError:
                self.facts.remove(atom)
                self._invalidate()
                raise
        return "fact"

    def retract_fact(self, text: str) -> str:
        """Take back an asserted fact (or switch an external off)."""
        from engine.asp import parse_atom

        symbol = parse_atom(text)
        atom = str(symbol)
        parameter = _parameter(symbol)
        if parameter is not None and parameter[1] in self.params.get(parameter[0], []):
            self.params[parameter[0]].remove(parameter[1])
            if not self.params[parameter[0]]:
                del self.params[parameter[0]]
            self._invalidate()
            return "parameter"
        if atom in self.facts:
            self.facts.remove(atom)
            self._invalidate()
            return "fact"
        program = self.asp()
        if program.is_external(atom):
            program.assign_external(atom, False)
            self.externals[atom] = False
            return "external"
        hint = did_you_mean(atom, self.facts + self.parameter_atoms()) or (
            "only facts asserted in this session can be retracted; "
            "edit the knowledge files for the others"
        )
        raise UnknownName(f"`{atom}` was not asserted in this session", hint=hint)

    def parameter_atoms(self) -> list[str]:
        """The run-time parameters set, as atoms: ``param(query,blue)``."""
        return [f"param({n},{v})" for n, values in self.params.items() for v in values]

    def add_entity(self, sort: str, name: str) -> tuple[bool, str]:
        """Add an entity to a KB folder's generated file; return (added, message).

        It goes to the ``learned.lp`` of the session folder that declares
        ``sort`` (the first of them, said in the message, when several do).
        An entity already in any file of the session is not added again.
        """
        from engine.kb_edit import add_entity, find_entity, find_entity_in, validate_name

        folders = self._editable_folders()
        validate_name(name)
        declaring = self._folders_declaring(sort, folders)
        where = find_entity_in(self.knowledge().lp_files, sort, name)
        root = declaring[0]
        if where is None and add_entity(root, sort, name):
            self.reload()
            note = (
                f" (sort `{sort}` is declared in {', '.join(map(str, declaring))}; "
                "written to the first)"
                if len(declaring) > 1
                else ""
            )
            return True, f"added {sort}({name}) to {root / GENERATED_FILE}{note}"
        where = where or find_entity(root, sort, name)
        return False, f"{sort}({name}) already exists" + (
            f" ({where.span})" if where else ""
        )

    def remove_entity(self, sort: str, name: str) -> str:
        """Remove an entity kbsdm added, from every session folder's
        ``learned.lp`` that holds it; return the message."""
        from engine.kb_edit import find_entity, find_entity_in, remove_entity

        folders = self._editable_folders()
        holders = [
            f
            for f in folders
            if (f / GENERATED_FILE).is_file()
            and find_entity_in([f / GENERATED_FILE], sort, name) is not None
        ]
        if not holders:  # the error of the folder that has it (hand-written) or declares the sort
            owner = next((f for f in folders if find_entity(f, sort, name)), None)
            holders = [owner or self._folders_declaring(sort, folders)[0]]
        for folder in holders:
            remove_entity(folder, sort, name)
        self.reload()
        return f"removed {sort}({name}) from " + ", ".join(
            str(f / GENERATED_FILE) for f in holders
        )

    def entities(self, sort: str | None = None) -> dict[str, list[str]]:
        """The entities of each sort in all the files of the session."""
        from engine.kb_edit import list_entities_in

        return list_entities_in(self.knowledge().lp_files, sort, where="this session")

    def _editable_folders(self) -> list[Path]:
        """The session's KB folders (where ``:add`` may write), in order."""
        folders = list(dict.fromkeys(p for p in self.paths if p.is_dir()))
        if not folders:
            raise EngineError(
                "this session has no knowledge base folder to edit (only single files)",
                hint="start the REPL with a KB folder, or `:load` one; `:add` writes "
                "its learned.lp",
            )
        return folders

    def _folders_declaring(self, sort: str, folders: list[Path]) -> list[Path]:
        """The folders among ``folders`` that declare ``sort``; an error when none does."""
        from engine.kb_edit import declared_sorts

        declaring = [f for f in folders if sort in declared_sorts(f)]
        if declaring:
            return declaring
        self.entities(sort)  # unknown in the whole session: its error, with did-you-mean
        raise EngineError(
            f"sort `{sort}` is not declared in a knowledge base folder of this session",
            details=[f"session folders: {', '.join(map(str, folders))}"],
            hint=f"`:add` writes the learned.lp of a folder that declares the sort; "
            f"declare `sort({sort}).` in a hand-written file of one",
        )

    # ------------------------------------------------------------ completion
    def words(self) -> list[str]:
        """Predicates, constants and P-log names for tab completion (cached)."""
        if self._words_cache is None:
            self._words_cache = self._collect_words()
        return self._words_cache

    def _collect_words(self) -> list[str]:
        words: set[str] = set()
        try:
            program = self.asp()
            words |= {name for name, _ in program.signatures()}
            for atom in program.facts():
                words |= {
                    str(a)
                    for a in atom.arguments
                    if a.type.name == "Function" and not a.arguments
                }
        except EngineError:
            pass
        if self.knowledge().plog_files:
            try:
                for attr, values in self.plog().attributes.items():
                    words.add(attr)
                    words |= set(values)
            except EngineError:
                pass
        return sorted(w for w in words if w)

    def attribute_words(self) -> list[str]:
        """The P-log attributes, what ``:marginal`` completes (not every predicate)."""
        if not self.knowledge().plog_files:
            return []
        try:
            return sorted(self.plog().attributes)
        except EngineError:
            return []


def _check_utf8(text: str) -> str:
    """``text``, refused when it holds bytes that were not UTF-8.

    Such bytes arrive as lone surrogates (Python's ``surrogateescape``),
    which clingo and the history file cannot encode.
    """
    try:
        text.encode("utf-8")
    except UnicodeEncodeError as exc:
        raw = text[exc.start].encode("utf-8", "surrogateescape")
        raise EngineError(
            f"the input is not valid UTF-8 text: byte 0x{raw.hex()} at column {exc.start + 1}",
            hint="type or pipe in UTF-8 text",
        ) from None
    return text


def _variables_of(program: Any, text: str) -> tuple[str, ...]:
    body = text.strip().removeprefix("?-").strip().rstrip(".")
    try:
        return tuple(program.query_variables(body))
    except EngineError:
        return ()


# -------------------------------------------------------------------- REPL
class _OutputClosed(Exception):
    """The REPL's standard output was closed (``kbsdm repl | head``): the
    session ends (:func:`run_repl` raises the :class:`BrokenPipeError`)."""


class _Repl:
    """The command interpreter, independent of the terminal."""

    def __init__(
        self,
        session: Session,
        out: Callable[[str], None],
        err: Callable[[str], None],
        *,
        debug: bool = False,
    ) -> None:
        self.session = session
        self.out = out
        self.err = err
        self.debug = debug
        self.last_error: EngineError | None = None
        self.done = False

    def interrupted(self, line: str = "") -> None:
        """Report a line cancelled by Ctrl-C (the session goes on).

        Cancelled during grounding, the grounder runs on in the background
        (clingo cannot stop it) with the program it was grounding, which is
        then dropped: the next query grounds the files again.  A cancelled
        ``:load`` leaves the session as it was (:meth:`Session.load` is all or
        nothing), which is said: the grounding note alone read as if the file
        were in the session.
        """
        words = line.split(None, 1)
        if words and words[0] == ":load":
            path = words[1].strip() if len(words) > 1 else ""
            self.err(f"interrupted: {path or 'the path'} was not loaded, the session is "
                     f"unchanged (`:load {path}` again to load it)")
        else:
            self.err("interrupted")
        if "engine.asp" in sys.modules:
            from engine.asp import grounding_in_background

            if grounding_in_background():
                self.session._invalidate()
                self.err("note: clingo's grounder cannot be stopped; it runs on in the background "
                         "until it ends (quit to end it); the next query grounds the files again")

    def handle(self, line: str) -> None:
        """Run one input line; no error ends the session.

        User errors print their first line and the first line of their hint
        (``:why`` shows the rest); a file
        the system refuses prints ``error: cannot read PATH: reason``; text
        that is not UTF-8 an error line; any other exception, a bug, one
        ``internal error:`` line (its traceback with ``kbsdm --debug repl``).
        KeyboardInterrupt passes through to the loop, which cancels the line.
        """
        text = line.strip()
        if not text or text.startswith("%"):
            return
        # (a query keeps its leading blanks, so that its errors' columns are those typed)
        typed = text if text.startswith(":") else line.rstrip("\r\n").rstrip()
        with printing_warnings(self.err):  # (each as it is raised, before a long wait)
            self.guard(lambda: self._dispatch(_check_utf8(typed)))

    def guard(self, action: Callable[[], object]) -> None:
        """Run ``action``; print any error it raises as one line, raise none
        (but :class:`_OutputClosed`: nothing can be printed any more)."""
        try:
            action()
        except _OutputClosed:
            raise
        except EngineError as exc:
            self._report(exc)
        except OSError as exc:
            from engine.cli import os_error_message

            self._report(EngineError(os_error_message(exc)))
        except UnicodeError as exc:
            self._report(EngineError(f"text that is not valid UTF-8: {exc}"))
        except Exception as exc:  # a bug: say so, keep the session
            self._internal_error(exc)

    def _report(self, exc: EngineError) -> None:
        self.last_error = exc
        line = exc.first_line()
        if line.endswith(":") and exc.details:
            # (clingo's "unsafe variables in:" goes on on the next line: the one
            # line said nothing without it)
            line += " " + " ".join(exc.details[0].split())
        if exc.hint:
            # (the hint was shown only by :why, which a newcomer does not know; QA 21)
            line += f"\n  hint: {exc.hint.splitlines()[0]}"
        self.err(line)

    def _internal_error(self, exc: Exception) -> None:
        if self.debug:
            self.err("".join(traceback.format_exception(exc)).rstrip())
        message = str(exc).splitlines()[0] if str(exc) else ""
        self.err(f"internal error: {type(exc).__name__}: {message}".rstrip(": "))
        if not self.debug:
            self.err("note: this is a bug; `kbsdm --debug repl` shows its traceback")

    def _dispatch(self, text: str) -> None:
        if not text.lstrip().startswith(":"):
            answer = self.session.ask(text)
            self.out(answer.render())
            note = answer.note(":mode brave") if isinstance(answer, AspAnswer) else None
            if note:
                self.err(f"note: {note}")
            return
        command, _, rest = text.partition(" ")
        rest = rest.strip()
        if command not in COMMANDS:
            # (in the message: the REPL prints an error's first line only)
            raise UnknownName(
                f"unknown command `{command}`; "
                + (did_you_mean(command, COMMANDS) or "`:help` lists the commands")
            )
        getattr(self, "cmd_" + command[1:])(rest)

    def _args(self, command: str, rest: str, count: int, *, optional: int = 0) -> list[str]:
        """The ``count`` words of ``rest`` (up to ``optional`` more); a usage
        error otherwise, so that ``:quit now`` does not quit and ``:facts x``
        is not read as ``:facts``."""
        args = rest.split()
        if not count <= len(args) <= count + optional:
            raise EngineError(f"usage: {COMMANDS[command].split('  ')[0].strip()}")
        return args

    def cmd_help(self, rest: str) -> None:
        self._args(":help", rest, 0)
        self.out(_HELP)

    def cmd_quit(self, rest: str) -> None:
        self._args(":quit", rest, 0)
        self.done = True

    def cmd_why(self, rest: str) -> None:
        self._args(":why", rest, 0)
        self.out(self.last_error.render() if self.last_error else "no error so far")

    def cmd_assert(self, rest: str) -> None:
        if not rest:
            raise EngineError("usage: :assert ATOM.")
        how = self.session.assert_fact(rest)
        atom = rest.rstrip(".").strip()
        self.out(
            f"asserted {atom}"
            + (" (external: no grounding)" if how == "external" else "")
            + (" (run-time parameter)" if how == "parameter" else "")
        )

    def cmd_retract(self, rest: str) -> None:
        if not rest:
            raise EngineError("usage: :retract ATOM.")
        self.session.retract_fact(rest)
        self.out(f"retracted {rest.rstrip('.').strip()}")

    def cmd_facts(self, rest: str) -> None:
        self._args(":facts", rest, 0)
        rows = [(p, "parameter") for p in self.session.parameter_atoms()]
        rows += [(f, "fact") for f in self.session.facts]
        rows += [
            (a, "external=" + str(v).lower()) for a, v in self.session.externals.items()
        ]
        self.out(format_table(("atom", "how"), rows) if rows else "no facts asserted")

    def cmd_add(self, rest: str) -> None:
        sort, name = self._args(":add", rest, 2)
        self.out(self.session.add_entity(sort, name)[1])

    def cmd_remove(self, rest: str) -> None:
        sort, name = self._args(":remove", rest, 2)
        self.out(self.session.remove_entity(sort, name))

    def cmd_entities(self, rest: str) -> None:
        sort = self._args(":entities", rest, 0, optional=1)
        entities = self.session.entities(sort[0] if sort else None)
        if not entities:
            # (an empty table's header alone said nothing; QA 21)
            self.out("(no sorts: the session's files declare none; a sort is a fact "
                     "`sort(S).` with its entities `S(name).`, e.g. `sort(door). door(left).`)")
            return
        self.out(
            format_table(
                ("sort", "entities"), [(s, ", ".join(n)) for s, n in entities.items()]
            )
        )

    def cmd_predicates(self, rest: str) -> None:
        self._args(":predicates", rest, 0)
        signatures = self.session.asp().signatures()
        self.out(format_table(("predicate",), [(f"{n}/{a}",) for n, a in signatures]))

    def cmd_load(self, rest: str) -> None:
        path = _load_path(rest)
        knowledge = self.session.load(path)
        self.session.asp()  # report errors in the new files now
        self.out(f"loaded {path} ({len(knowledge.files)} files in the session)")

    def cmd_reload(self, rest: str) -> None:
        self._args(":reload", rest, 0)
        knowledge = self.session.reload()
        self.session.asp()
        self.out(f"reloaded {len(knowledge.files)} files")

    def cmd_marginal(self, rest: str) -> None:
        if not rest:
            raise EngineError("usage: :marginal ATTR [| a=v, do(b=w)]")
        distribution = self.session.marginal(rest, no_value=True)
        missing = distribution.pop(None)
        rows = [(value, format_probability(p)) for value, p in distribution.items()]
        if missing > _NO_VALUE_TOLERANCE:
            # (an attribute whose random rule holds only in some worlds: its rows
            # sum to less than 1; the rest is the mass of the worlds where it has none)
            rows.append(("(no value)", format_probability(missing)))
        self.out(format_table(("value", "probability"), rows))

    def cmd_mode(self, rest: str) -> None:
        (mode,) = self._args(":mode", rest, 1)
        if mode not in ("cautious", "brave"):
            raise UnknownName(
                f"unknown mode `{mode}`",
                hint=did_you_mean(mode, ["cautious", "brave"])
                or "use `cautious` or `brave`",
            )
        self.session.mode = mode
        self.out(f"mode {mode}")


def _load_path(rest: str) -> str:
    """The path of ``:load PATH``: as typed when that names a file or folder
    (spaces included: ``:load sp ace/b.lp``), else read as a shell word
    (``:load "sp ace/b.lp"``, ``:load sp\\ ace/b.lp``).

    Raises
    ------
    EngineError
        No path, an empty one (``:load ""``), an unclosed quote, or several
        words naming nothing.
    """
    usage = f"usage: {COMMANDS[':load'].split('  ')[0].strip()}"
    if not rest:
        raise EngineError(usage, details=["the path is missing"])
    if Path(rest).exists():
        return rest
    hint = f'{usage}; quote a path with spaces: :load "my kb/a.lp"'
    try:
        words = shlex.split(rest)
    except ValueError as exc:  # (`No closing quotation`)
        raise EngineError(f"cannot read `{rest}` as a path: {str(exc).lower()}",
                          hint=hint) from None
    if len(words) != 1:
        raise EngineError(
            f"no file or folder `{rest}`, and it is {len(words)} words, not one quoted path",
            hint=hint,
        )
    if not words[0]:
        # (`:load ""`: the empty path is the current folder to pathlib)
        raise EngineError(usage, details=[f"the path `{rest}` is empty"])
    return words[0]


def _history_path() -> Path:
    return Path(os.environ.get("KBSDM_HISTORY") or Path.home() / ".kbsdm_history")


def _history_problem(path: Path) -> str | None:
    """Why the history file ``path`` cannot be used, or None.

    It must be readable (when it exists) and open for appending (which
    creates it): a folder, a read-only home or an unreadable file is found
    here, before the prompt, not on every line.
    """
    from engine.cli import os_error_message

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("ab"):
            pass
        with path.open("rb"):
            pass
    except OSError as exc:
        return os_error_message(exc)
    return None


def _file_history(path: Path) -> Any:
    """A prompt_toolkit ``FileHistory`` over ``path`` that never raises.

    Loading or storing that fails later (the file removed and a folder put in
    its place, a full disk) turns the history off: the reason is kept in
    ``problem`` for the loop to print once, and the session goes on without
    history (prompt_toolkit would print a traceback on every line).
    """
    from prompt_toolkit.history import FileHistory

    from engine.cli import os_error_message

    class _SafeFileHistory(FileHistory):
        problem: str | None = None
        reported = False

        def load_history_strings(self) -> Iterable[str]:
            if self.problem is None:
                try:
                    return list(super().load_history_strings())
                except OSError as exc:
                    self.problem = os_error_message(exc)
            return []

        def store_string(self, string: str) -> None:
            if self.problem is None:
                try:
                    super().store_string(string)
                except OSError as exc:
                    self.problem = os_error_message(exc)

    return _SafeFileHistory(str(path))


def _banner(session: Session) -> str:
    from engine.cli import _version

    files = len(session.knowledge().files) if session.paths else 0
    kb = ", ".join(str(p) for p in session.paths) or "no knowledge base"
    return (
        f"% kbsdm {_version()}: {kb} ({files} files). "
        "Type :help for help, Ctrl-D to exit."
    )


def run_repl(
    session: Session,
    *,
    stdin: IO[str] | None = None,
    stdout: IO[str] | None = None,
    stderr: IO[str] | None = None,
    interactive: bool | None = None,
    debug: bool = False,
) -> int:
    """Run the REPL until end of input or ``:quit``; return the exit status.

    With a terminal on both ends the prompt_toolkit front end is used (history
    file ``$KBSDM_HISTORY`` or ``~/.kbsdm_history``, tab completion); otherwise
    lines are read one by one from ``stdin`` (bytes that are not UTF-8 give
    an error line, not the end of the session).  ``debug`` prints the
    traceback of internal errors.  A history file that cannot be read or
    written gives one warning and a session without history.

    Raises
    ------
    BrokenPipeError
        ``stdout`` was closed (``kbsdm repl KB | head``): the session ends at
        once, with no error line per remaining input (the CLI ends quietly).
    """
    stdin = stdin or sys.stdin
    stdout = stdout or sys.stdout
    stderr = stderr or sys.stderr

    def out(text: str) -> None:
        try:
            print(text, file=stdout, flush=True)
        except BrokenPipeError as exc:
            raise _OutputClosed() from exc

    def err(text: str) -> None:
        print(text, file=stderr, flush=True)

    repl = _Repl(session, out, err, debug=debug)
    if interactive is None:
        interactive = stdin.isatty() and stdout.isatty()
    try:
        if interactive:
            out(_banner(session))
        if session.paths:  # report a broken KB at once, but keep running
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", EngineWarning)
                repl.guard(session.asp)
        if interactive:
            return _interactive(repl, session, out, err)
        reconfigure = getattr(stdin, "reconfigure", None)
        if callable(reconfigure):  # keep undecodable bytes for an error line
            reconfigure(errors="surrogateescape")
        for line in stdin:
            try:
                repl.handle(line)
            except KeyboardInterrupt:
                repl.interrupted(line)
            if repl.done:
                break
        return 0
    except _OutputClosed as exc:
        # The reader of the output went away: the remaining lines have no one
        # to answer to.  The CLI ends quietly on it, as `kbsdm query | head` does.
        raise exc.__cause__ from None


def _listen_for_ctrl_c() -> None:
    """Make Ctrl-C reach the REPL even when it was started with SIGINT ignored.

    A shell without job control starts background commands (``cmd &``,
    ``nohup``) with SIGINT ignored, and Python then installs no handler of
    its own, so Ctrl-C on the REPL's terminal would neither cancel a query
    nor clear a line.  At a terminal the user's Ctrl-C is meant for us.
    """
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _interactive(
    repl: _Repl,
    session: Session,
    out: Callable[[str], None],
    err: Callable[[str], None],
) -> int:
    from prompt_toolkit import PromptSession
    from prompt_toolkit.completion import Completer, Completion

    _listen_for_ctrl_c()

    class _Completer(Completer):
        def get_completions(self, document, complete_event):
            word = document.get_word_before_cursor(WORD=True)
            line = document.text_before_cursor
            if line.lstrip() == word and word.startswith(":"):
                candidates: Iterable[str] = COMMANDS
            elif re.match(r"\s*:marginal\s+[A-Za-z0-9_]*$", line):
                # (the attribute: `:marginal ra` offered `random`, a predicate)
                candidates = session.attribute_words()
            else:
                word = re.split(r"[^A-Za-z0-9_]", word)[-1]
                candidates = session.words()
            for candidate in candidates:
                if candidate.startswith(word) and candidate != word:
                    yield Completion(candidate, start_position=-len(word))

    path = _history_path()
    problem = _history_problem(path)
    history = None if problem else _file_history(path)
    if problem:
        err(f"warning: history disabled: {problem}")
    prompt = PromptSession(history=history, completer=_Completer())
    while not repl.done:
        try:
            line = prompt.prompt("?- ")
        except KeyboardInterrupt:
            continue  # Ctrl-C at the prompt clears the line
        except EOFError:
            break
        finally:
            if history is not None and history.problem and not history.reported:
                history.reported = True
                err(f"warning: history disabled: {history.problem}")
        try:
            repl.handle(line)
        except KeyboardInterrupt:
            repl.interrupted(line)
    return 0


def answers_json(answer: Answer) -> str:
    """One JSON line for an answer (``kbsdm query --json``); strict JSON, a
    non-finite number is ``null``."""
    from engine.commands._json import dumps

    return dumps(answer.to_json(), sort_keys=False)


def _parameter(symbol: Any) -> tuple[str, str] | None:
    """``(name, value)`` of an atom ``param(name, value)`` (from :func:`parse_atom`), else None."""
    if symbol.name == "param" and len(symbol.arguments) == 2:
        return str(symbol.arguments[0]), str(symbol.arguments[1])
    return None



def _check_state_atom(program: Any, symbol: Any) -> None:
    """Refuse ``:assert holds(F, V).`` / ``holds(S).`` that names no state of the model.

    The model vocabulary declares ``holds(F, V)`` external for every
    ``value(F, V)`` and ``holds(S)`` for every ``special(S)``, so a declared
    state atom never gets here; an undeclared one (``holds(tiger, lefft)``)
    was asserted as a plain fact, and the lifted rules then grounded over the
    typo.  The compiler refuses the same atom in a file with a did-you-mean;
    so does this.  A KB with no ``value/2`` (not a model) is left alone.
    """
    if symbol.name != "holds" or len(symbol.arguments) not in (1, 2):
        return
    values: dict[str, list[str]] = {}
    for v in program.facts("value", 2):
        values.setdefault(str(v.arguments[0]), []).append(str(v.arguments[1]))
    # (terminal/1 too: kb/lib derives special(S) from it, and a session may run without kb/lib)
    specials = sorted({str(s.arguments[0]) for name in ("special", "terminal")
                       for s in program.facts(name, 1)})
    if not values and not specials:
        return
    if len(symbol.arguments) == 1:
        name = str(symbol.arguments[0])
        if name in specials:
            return
        hint = (f"`{name}` is a factor: assert its value with `holds({name}, V)`"
                if name in values else did_you_mean(name, specials)
                or f"special states: {', '.join(specials) or '(none)'}")
        raise UnknownName(f"unknown special state `{name}` in `{symbol}`", hint=hint)
    factor, value = (str(a) for a in symbol.arguments)
    if value in values.get(factor, ()):
        return
    if factor not in values:
        raise UnknownName(
            f"unknown factor `{factor}` in `{symbol}`",
            hint=did_you_mean(factor, values) or f"factors: {', '.join(values)}",
        )
    raise UnknownName(
        f"unknown value `{value}` of factor `{factor}` in `{symbol}`",
        hint=did_you_mean(value, values[factor]) or f"values: {', '.join(values[factor])}",
    )
