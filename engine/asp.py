"""A thin adapter around one long-lived :class:`clingo.Control`.

:class:`AspProgram` loads ASP knowledge files, grounds them, enumerates answer
sets, answers queries such as ``item(X)`` and switches run-time facts declared
``#external`` on and off without grounding again.  It is the only module that
talks to clingo, so a future clingo API change is absorbed here.

Diagnostics
-----------
clingo reports problems through its logger, not in its exceptions (which only
say "parsing failed").  Every message is captured and re-raised as a kbsdm
error whose first line keeps clingo's own location text::

    kb/dialog/entities.lp:3:1-2: error: syntax error, unexpected <IDENTIFIER>

Syntax errors raise :class:`~engine.errors.KBSyntaxError`, grounding errors
(unsafe variables, ...) :class:`~engine.errors.KBGroundingError`.  clingo's
informational messages ("atom does not occur in any rule head") are not
errors: they are issued as :class:`~engine.errors.EngineWarning` and kept in
:attr:`AspProgram.warnings`.  Text given to :meth:`AspProgram.add` is
reported under the label the caller gives (clingo itself would say
``<block>`` or ``<string>``).

Knowledge files are data: a ``#script`` block is refused (with its location)
unless the caller passes ``allow_scripts=True``; clingo is never given a way to
run Python otherwise.

``#show`` directives are accepted and ignored: this API always works on all
atoms of an answer set, so brave and cautious consequences are exact whether
or not a file hides some predicates.
"""

from __future__ import annotations

import os
import re
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import clingo
from clingo import ast

from engine.errors import (
    EngineError,
    EngineWarning,
    KBGroundingError,
    KBSyntaxError,
    KnowledgeError,
    Note,
    SourceSpan,
    UnknownName,
)
from engine.parameters import (
    DECL,
    Params,
    declaration_rules,
    is_parameter,
    parameter_facts,
    parameter_problems,
    parameter_symbols,
)

__all__ = [
    "AspProgram", "as_the_author_sees", "as_written", "check_file", "check_text", "clingo_span", "file_lines", "parse_atom",
    "parse_message",
]

#: Atoms the adapter adds for its own bookkeeping start with this prefix and
#: never appear in results.
_PRIVATE = "__kbsdm_"

#: clingo's location text: ``path:L:C``, ``path:L:C-E`` or ``path:L:C-L2:E``.
_LOCATION = re.compile(
    r"^(?P<path>.+?):(?P<line>\d+):(?P<col>\d+)"
    r"(?:-(?P<a>\d+)(?::(?P<b>\d+))?)?: (?P<kind>error|info|warning|note): (?P<msg>.*)$"
)
_POSITION = re.compile(
    r"(?P<path><kbsdm:\d+>|<string>|<block>):(?P<rest>\d+:\d+(?:-\d+(?::\d+)?)?)"
)
_NO_LOCATION = re.compile(
    r"^(?P<path>[^:]+): (?P<kind>error|info|warning): (?P<msg>.*)$"
)

#: Statements never passed to clingo: ``#show`` (this API works on all
#: atoms) and comments (clingo >= 5.8 reports them as statements).
_DROPPED = frozenset(
    getattr(ast.ASTType, name)
    for name in ("ShowSignature", "ShowTerm", "Comment")
    if hasattr(ast.ASTType, name)
)

_SCRIPT_HINT = (
    "knowledge files hold data only; to run a trusted script pass "
    "`allow_scripts=True` (command line: `--allow-scripts`)"
)


_FILE_LINES: dict[tuple[str, int, int], list[str] | None] = {}


def file_lines(path: str | Path) -> list[str] | None:
    """The lines of a knowledge file as clingo read it (None: unreadable or not UTF-8).

    For turning clingo's byte columns into characters
    (:meth:`~engine.errors.SourceSpan.in_characters`); kept while the file's
    size and modification time stay the same.
    """
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _FILE_LINES:
        try:
            lines: list[str] | None = Path(path).read_bytes().decode("utf-8").split("\n")
        except (OSError, UnicodeDecodeError):
            lines = None
        if len(_FILE_LINES) >= 64:
            _FILE_LINES.clear()
        _FILE_LINES[key] = lines
    return _FILE_LINES[key]


def as_written(span: SourceSpan, lines: Sequence[str] | None) -> str | None:
    """The text of ``span`` in ``lines``, on one line (None: not there).

    What an error shows of a rule as its author wrote it, where clingo would
    echo its own rendering (or kbsdm's rewrite of it).
    """
    last = span.end_line or span.line
    if lines is None or span.column < 1 or span.end_column is None or last > len(lines):
        return None
    if last == span.line:
        text = lines[span.line - 1][span.column - 1 : span.end_column - 1]
    else:
        text = "\n".join([lines[span.line - 1][span.column - 1 :], *lines[span.line : last - 1],
                          lines[last - 1][: span.end_column - 1]])
    text = " ".join(text.split())
    return text or None


def as_the_author_sees(
    span: SourceSpan | None, message: str, details: Sequence[str], notes: Sequence[Note],
    lines_of: Callable[[str], Sequence[str] | None] = file_lines,
) -> tuple[SourceSpan | None, list[str], list[Note]]:
    """A clingo message's span, details and notes as the files' author reads them.

    Columns in characters, not clingo's bytes; an unsafe rule as written, not
    clingo's echo of it (nor of kbsdm's rewrite).  ``lines_of``: a file's (or
    an added text's) lines by its label.
    """
    details, notes = list(details), list(notes)
    if span is None:
        return span, details, notes
    lines = lines_of(span.path)
    span = span.in_characters(lines)
    notes = [n.in_characters(lines_of(n.span.path) if n.span else None) for n in notes]
    if message.startswith("unsafe variables"):
        written = as_written(span, lines)
        details = [written] if written else details
    return span, details, notes


def clingo_span(path: str, line: int, column: int, end_line: int | None = None,
                end_column: int | None = None) -> SourceSpan:
    """A span of a file from clingo's positions, its columns counted in characters."""
    return SourceSpan(path, line, column, end_line, end_column).in_characters(file_lines(path))


def _span(match: re.Match[str]) -> SourceSpan:
    line, col = int(match["line"]), int(match["col"])
    end_line: int | None = None
    end_col: int | None = None
    if match["b"] is not None:
        end_line, end_col = int(match["a"]), int(match["b"])
    elif match["a"] is not None:
        end_col = int(match["a"])
    return SourceSpan(match["path"], line, col, end_line, end_col)


#: A decimal literal, which clingo cannot read (``-1.5``, ``0.85``, ``1.5e-3``).
_DECIMAL = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?")


def decimal_hint(lines: Sequence[str] | None, span: SourceSpan | None, message: str) -> str | None:
    """A hint for clingo's syntax error at the ``.`` of an unquoted decimal.

    ``reward(left, -1.5).`` gives clingo's bare ``syntax error, unexpected .``
    at the decimal point: clingo has integers only, and a decimal is written
    as a string.  ``lines`` are the text of the file the span names.
    """
    if (span is None or not lines or not message.startswith("syntax error")
            or not 0 < span.line <= len(lines) or span.column < 1):
        return None
    line = lines[span.line - 1]
    for match in _DECIMAL.finditer(line):
        dot = match.group().index(".") + match.start() + 1  # 1-based column of the point
        if dot == span.column:
            number = match.group()
            return (f"clingo has integers only: write the decimal `{number}` as a string, "
                    f'"{number}" (or a rational "N/D", or a pair (N, D))')
    return None


def _clean_detail(text: str) -> str:
    """Drop clingo's internal ``[#inc_base];`` literal from echoed rules."""
    text = re.sub(r"\[#inc_[A-Za-z0-9_]+\];?", "", text)
    return text.replace(":-.", ".")


def parse_message(
    text: str,
) -> tuple[SourceSpan | None, str, str, list[str], list[Note]]:
    """Split one clingo message into its parts.

    Returns
    -------
    tuple
        ``(span, kind, message, details, notes)``: kind is ``error``, ``info``
        or ``warning``; details are the indented continuation lines; notes are
        clingo's ``note:`` lines with their own locations.
    """
    lines = [ln for ln in text.rstrip("\n").split("\n")]
    head = lines[0] if lines else ""
    match = _LOCATION.match(head)
    span: SourceSpan | None = None
    if match is not None:
        span, kind, message = _span(match), match["kind"], match["msg"]
    else:
        plain = _NO_LOCATION.match(head)
        kind, message = (plain["kind"], plain["msg"]) if plain else ("error", head)
    details: list[str] = []
    notes: list[Note] = []
    for line in lines[1:]:
        note = _LOCATION.match(line)
        if note is not None and note["kind"] == "note":
            notes.append(Note(note["msg"], _span(note)))
        elif line.strip():
            details.append(_clean_detail(line.strip()))
    return span, kind, message.rstrip(), details, notes


# ---------------------------------------------------------------- lexical check
#: clingo's integers are 32-bit: a literal outside this range wraps silently
#: (``99999999999`` is read as 1215752191).
INT_MIN, INT_MAX = -(2**31), 2**31 - 1

#: Deepest nesting of parentheses let through to clingo: its grounder dies of
#: a stack overflow (SIGSEGV, no message) on a term nested about 70,000 deep
#: (measured with clingo 5.8 on 25 Dec 2026: 50,000 grounded, 70,000 crashed).
MAX_NESTING = 10_000

#: clingo's tokens as far as the check needs them.  Strings follow clingo's
#: lexer exactly (escapes ``\\"``, ``\\\\`` and ``\\n`` only, no newline): a
#: quote that does not start a valid string is a character of its own, and
#: the text after it is code again, as clingo reads it.
_TOKEN = re.compile(
    r"""(?P<space>[ \t\r\n]+)
      | (?P<block>%\*)
      | (?P<comment>%[^\n]*)
      | (?P<string>"(?:[^\\"\n]|\\[\\"n])*")
      | (?P<script>\#script\b)
      | (?P<directive>\#[A-Za-z_]+)
      | (?P<name>[_']*[A-Za-z][A-Za-z0-9_']*)
      | (?P<number>0x[0-9A-Fa-f]+|0o[0-7]+|0b[01]+|0|[1-9][0-9]*)
      | (?P<control>[\x00-\x08\x0b\x0c\x0e-\x1f\x7f])
      | (?P<ascii>[\x00-\x7f])
      | (?P<other>.)""",
    re.VERBOSE | re.DOTALL,
)
_BLOCK_EDGE = re.compile(r"%\*|\*%")
_SCRIPT_END = re.compile(r"#end\s*\.")
_OPERAND_END = frozenset({"name", "number", "string"})
#: Text that is ASCII and has none of these cannot hold a problem (an
#: out-of-range literal has at least 10 decimal, 8 hex, 11 octal or 32
#: binary digits), so the token-by-token pass is skipped for it.
#: A control character other than tab, newline and carriage return is one
#: too: clingo's lexer refuses it in code (\f and \v are no white space for
#: it), and a NUL byte anywhere, even in a comment, ends its reading of the
#: text silently or with a message that names nothing.
_MAYBE_PROBLEM = re.compile(
    r"\d{10}|0x[0-9A-Fa-f]{8}|0o[0-7]{11}|0b[01]{32}|#include|[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]"
)
_CONTROL_HINT = "control characters are not part of ASP text; remove it (`cat -A` shows it)"

_NON_ASCII_HINT = (
    "clingo names and numbers are ASCII; write other text in a quoted string "
    '(`item("café")`) or in a comment'
)


@dataclass(frozen=True, slots=True)
class _Problem:
    """A lexical problem at ``text[start:end]``."""

    start: int
    end: int
    message: str
    hint: str
    details: tuple[str, ...] = ()


@dataclass
class _Scan:
    """What one pass over ASP text found: the first problem, the includes."""

    problem: _Problem | None = None
    includes: list[str] = field(default_factory=list)


def _skip_block_comment(text: str, pos: int) -> int:
    """The end of a ``%* ... *%`` comment opened before ``pos`` (they nest)."""
    depth = 1
    while depth:
        edge = _BLOCK_EDGE.search(text, pos)
        if edge is None:
            return len(text)  # unterminated: clingo reports it
        depth += 1 if edge.group() == "%*" else -1
        pos = edge.end()
    return pos


def _character(ch: str) -> str:
    """``'é' (U+00E9)``, or the byte of a surrogate escape (undecodable input)."""
    code = ord(ch)
    if 0xDC80 <= code <= 0xDCFF:
        return f"byte 0x{code - 0xDC00:02x} (the text is not UTF-8)"
    if not ch.isprintable():  # a control character is shown by its code only
        return f"character U+{code:04X}"
    return f"character '{ch}' (U+{code:04X})"


def _scan(text: str) -> _Scan:
    """One pass over ASP text the way clingo's lexer reads it.

    Finds the first character clingo cannot take (a non-ASCII one outside
    strings and comments: clingo's message about it would carry a broken
    UTF-8 sequence, which crashes its Python binding; a control character
    outside strings and comments, which clingo's message would print raw; a
    NUL byte anywhere, at which clingo stops reading) and the first integer
    literal outside 32 bits; collects ``#include "file".`` targets.
    """
    scan = _Scan()
    deep = text.count("(") > MAX_NESTING  # (else no term can nest that deep)
    if not deep and text.isascii() and _MAYBE_PROBLEM.search(text) is None:
        return scan
    depth = 0
    nul = text.find("\x00")  # refused anywhere, comments and strings too
    recent: list[tuple[str, str]] = []  # the last two significant tokens
    pos = 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        assert match is not None  # `other` matches any character
        kind, token, start, pos = match.lastgroup, match.group(), match.start(), match.end()
        if kind == "block":
            pos = _skip_block_comment(text, pos)
        elif kind == "script":
            end = _SCRIPT_END.search(text, pos)
            pos = len(text) if end is None else end.end()
        if 0 <= nul < pos:
            scan.problem = _Problem(
                nul, nul + 1, f"unexpected {_character(chr(0))}", _CONTROL_HINT
            )
            return scan
        if kind == "control":
            scan.problem = _Problem(
                start, pos, f"unexpected {_character(token)}", _CONTROL_HINT
            )
            return scan
        if kind in ("space", "comment", "block", "script"):
            continue
        if kind == "other":
            scan.problem = _Problem(
                start, pos, f"unexpected {_character(token)}", _NON_ASCII_HINT
            )
            return scan
        if kind == "number":
            scan.problem = _number_problem(token, start, pos, recent)
            if scan.problem is not None:
                return scan
        if deep and kind == "ascii" and token in "()":
            depth = depth + 1 if token == "(" else max(0, depth - 1)
            if depth > MAX_NESTING:
                scan.problem = _Problem(
                    start, pos, f"parentheses nested more than {MAX_NESTING} levels deep",
                    "write the structure as facts that name their parts "
                    "(`part(t1, f, t2).`) instead of one nested term",
                    ("clingo's grounder overflows its stack on terms nested some tens of "
                     "thousands deep (the process is killed, no error given)",),
                )
                return scan
        if kind == "string" and recent and recent[-1] == ("directive", "#include"):
            scan.includes.append(token[1:-1].replace('\\"', '"').replace("\\\\", "\\"))
        recent = [*recent[-1:], (kind or "", token)]
    return scan


def _number_problem(
    token: str, start: int, end: int, recent: list[tuple[str, str]]
) -> _Problem | None:
    """The problem with an integer literal that does not fit in 32 bits, if any."""
    value = int(token, 0)
    if value <= INT_MAX:
        return None
    negated = bool(recent) and recent[-1] == ("ascii", "-") and (
        len(recent) < 2
        or (recent[-2][0] not in _OPERAND_END and recent[-2][1] not in (")", "_"))
    )
    if negated and -value >= INT_MIN:
        return None
    shown = f"-{token}" if negated else token
    return _Problem(
        start - 1 if negated else start,
        end,
        f"integer {shown} is out of range",
        f'write it as a quoted string ("{shown}"); the model vocabulary reads '
        'numbers in strings exactly ("0.85", "17/20")',
        (
            f"clingo integers are 32-bit ({INT_MIN} to {INT_MAX}); "
            "a larger literal would silently wrap around",
        ),
    )


def _problem_error(problem: _Problem, text: str, label: str, column: int) -> KBSyntaxError:
    line = text.count("\n", 0, problem.start) + 1
    line_start = text.rfind("\n", 0, problem.start) + 1
    shift = column if line == 1 else 0
    col = problem.start - line_start + 1 + shift
    end_col = problem.end - line_start + 1 + shift
    return KBSyntaxError(
        problem.message,
        span=SourceSpan(label, line, col, None, end_col),
        details=problem.details,
        hint=problem.hint,
    )


def check_text(text: str, label: str, *, column: int = 0) -> list[str]:
    """Refuse ASP text that clingo would crash on or read wrongly.

    clingo's identifiers and numbers are ASCII and its integers 32-bit.  A
    non-ASCII character outside strings and comments makes clingo report an
    error that its Python binding cannot decode (the process aborts), and an
    integer literal beyond 32 bits wraps around silently; both are reported
    here, before clingo sees the text.  Strings and comments may hold any
    text.

    Parameters
    ----------
    text
        ASP program text (or a query body, a term).
    label
        How diagnostics name the text: a path, ``<query>``, ...
    column
        Columns to add on the first line (text cut out of a longer line).

    Returns
    -------
    list of str
        The files named by ``#include "file".`` directives, as written.

    Raises
    ------
    KBSyntaxError
        At the offending character or literal, with a hint.

    Examples
    --------
    >>> check_text('item("café"). % café', "x.lp")
    []
    >>> check_text("item(café).", "x.lp")
    Traceback (most recent call last):
    ...
    engine.errors.KBSyntaxError: x.lp:1:9-10: error: unexpected character 'é' (U+00E9)
    hint: clingo names and numbers are ASCII; write other text in a quoted string (`item("café")`) or in a comment
    """
    scan = _scan(text)
    if scan.problem is not None:
        raise _problem_error(scan.problem, text, label, column)
    return scan.includes


def check_file(path: str | Path, *, _seen: set[Path] | None = None) -> None:
    """:func:`check_text` for a file and the files it includes.

    Raises
    ------
    KBSyntaxError
        The file is not UTF-8, or :func:`check_text` refuses its text.
    EngineError
        The file cannot be read.
    """
    from engine.knowledge import read_text

    path = Path(path)
    seen = set() if _seen is None else _seen
    key = path.resolve()
    if key in seen:
        return
    seen.add(key)
    for name in check_text(read_text(path), str(path)):
        # clingo looks beside the including file first, then in the working folder
        for candidate in (path.parent / name, Path(name)):
            if candidate.is_file():
                check_file(candidate, _seen=seen)
                break


#: How much of the text clingo echoes in a message (the atom of "atom does
#: not occur in any rule head: ...") is shown: a 200,000-character query
#: atom made a 200 KB warning.
_ECHO_LIMIT = 80


def _clip(text: str) -> str:
    """``text`` with the part clingo echoes (after the first ``: ``, or all
    of it) cut to :data:`_ECHO_LIMIT` characters, then ``…`` and its length."""
    head, sep, echoed = text.partition(": ")
    if not sep:
        head, echoed = "", text
    if len(echoed) <= _ECHO_LIMIT:
        return text
    return f"{head}{sep}{echoed[:_ECHO_LIMIT]}… ({len(echoed)} characters)"


class _Source:
    """What the adapter remembers about one piece of program text."""

    __slots__ = ("end", "label", "offset", "text")

    def __init__(self, label: str, text: str | None, offset: int = 0,
                 end: tuple[int, int] | None = None) -> None:
        self.label = label
        self.text = text
        self.offset = offset  # columns to subtract on line 1 (query wrapper)
        # (query wrapper) the line of the period added after the text, and where
        # the text ends (line, column): a position on that line is the text's end
        self.end = end


_python_enabled = False


def _enable_python() -> None:
    """clingo's ``enable_python``, once per process: each call registers the
    Python script runner again, and every later ``#script`` block then ran
    once per registration (a second program with scripts ran its own twice).
    """
    global _python_enabled
    if not _python_enabled:
        from clingo.script import enable_python

        enable_python()
        _python_enabled = True


class AspProgram:
    """One clingo program: files and text, grounded in parts, solved many times.

    Parameters
    ----------
    files
        ASP files to load, in order (``#include`` directives are followed).
    program
        Extra program text, reported under the label ``<program>``.
    allow_scripts
        Allow ``#script`` blocks (they run arbitrary code).  Off by default.
    arguments
        Extra clingo command-line arguments (``["--const", "n=3"]`` ...).
    parameters
        Read ``#external param(N, V) : Body.`` as run-time parameters, as the
        model compiler does (:mod:`engine.parameters`): the values given here
        (``{"query": ["blue"]}``) are true, every other one false, all before
        grounding.  ``None`` (the default) keeps them externals to switch on
        and off after grounding, which makes the grounder build every
        combination they allow.

    Raises
    ------
    KBSyntaxError
        A file does not parse.
    UnknownName
        (When grounding) a parameter value set that the program does not declare.
    KnowledgeError
        A file holds a ``#script`` block and scripts are not allowed.
    EngineError
        A file does not exist.

    Examples
    --------
    >>> p = AspProgram(program="item(coffee). item(tea). #external here(coffee).")
    >>> [b["X"].name for b in p.query("item(X)")]
    ['coffee', 'tea']
    >>> p.query("here(coffee)")
    []
    >>> p.assign_external("here(coffee)", True)
    >>> p.query("here(coffee)")
    [{}]
    """

    def __init__(
        self,
        files: Sequence[str | Path] = (),
        *,
        program: str = "",
        allow_scripts: bool = False,
        arguments: Sequence[str] = (),
        parameters: Params | None = None,
    ) -> None:
        self.files: tuple[Path, ...] = tuple(Path(f) for f in files)
        self._parameters = None if parameters is None else parameter_symbols(parameters)
        self.allow_scripts = allow_scripts
        self.warnings: list[str] = []
        self._messages: list[tuple[clingo.MessageCode, str]] = []
        self._sources: dict[str, _Source] = {}
        self._grounded = False
        self._broken: KnowledgeError | None = None
        self._part_sources: dict[str, str] = {}
        self._counter = 0
        self._lock = threading.Lock()
        self._arguments = list(arguments)
        # What made the control what it is, to build it again without the
        # queries (see :meth:`_rebuild`): ("text", part, text), ("statements",
        # [ast]), ("ground", parts), ("assign", atom, value), ("release", atom).
        self._journal: list[tuple[Any, ...]] = []
        self._statements = 0  # statements in the journal
        self._build_seconds = 0.0  # time the journal's parsing and grounding took
        self._in_query = False
        self._query_statements = 0  # statements of queries in the control
        self._query_overhead = 0.0  # estimated time they cost later queries
        # (a rebuild is asked for once the overhead exceeds the build's time
        # times this factor, doubled after each rebuild that failed)
        self._rebuild_factor = 1.0
        self._has_scripts = False  # (a #script was given: never rebuilt)
        self.rebuilds = 0
        self.failed_rebuilds = 0
        self._several: bool | None = None  # (several_answer_sets, until the program changes)
        self.optimizes = False
        if allow_scripts:
            _enable_python()
        started = time.process_time()  # (CPU time: a loaded machine's waits are no cost)
        self._ctl = self._new_control()
        self._build_seconds = time.process_time() - started
        if self._parameters is not None:
            facts = parameter_facts(self._parameters)
            self._ctl.add("base", [], facts)
            self._journal.append(("text", "base", facts))
        if self.files:
            self._load(self.files)
        if program:
            self.add(program, label="<program>")

    # ------------------------------------------------------------------ input
    @property
    def control(self) -> clingo.Control:
        """The underlying :class:`clingo.Control` (for advanced use).

        A query may replace it with a new control built from the same text
        (:meth:`_rebuild`): fetch it again after a query, and make changes
        through this class (a change made on the control itself is not
        carried over).
        """
        return self._ctl

    def _new_control(self) -> clingo.Control:
        return clingo.Control(list(self._arguments), logger=self._log, message_limit=1000)

    def _log(self, code: clingo.MessageCode, text: str) -> None:
        self._messages.append((code, text))

    def _load(self, files: Iterable[Path]) -> None:
        from engine.knowledge import no_such_path

        paths = []
        for path in files:
            if not path.is_file():
                raise no_such_path(path)
            check_file(path)
            paths.append(str(path))
        self._parse(lambda cb: ast.parse_files(paths, cb, logger=self._log), None)

    def add(
        self,
        text: str,
        *,
        name: str = "base",
        params: Sequence[str] = (),
        label: str = "<input>",
    ) -> None:
        """Add program text to the program part ``name`` (not grounded yet).

        Parameters
        ----------
        text
            ASP rules.  ``#program`` directives inside it start other parts.
        name, params
            The part the text belongs to until its first ``#program``.
        label
            How diagnostics name this text (``<query>``, a file name, ...).

        Raises
        ------
        KBSyntaxError
            The text does not parse; the location is ``label:line:col``.
        """
        check_text(text, label)
        self._add(text, name=name, params=params, label=label, offset=0)

    def _add(
        self, text: str, *, name: str, params: Sequence[str], label: str, offset: int
    ) -> None:
        self._counter += 1
        internal = f"<kbsdm:{self._counter}>"
        self._sources[internal] = _Source(label, text, offset)
        self._part_sources[name] = internal

        def relabel(loc: ast.Location) -> ast.Location:
            return ast.Location(
                ast.Position(internal, loc.begin.line, loc.begin.column),
                ast.Position(internal, loc.end.line, loc.end.column),
            )

        first = [True]

        def rewrite(stm: ast.AST) -> ast.AST:
            loc = relabel(stm.location)
            if first[0] and stm.ast_type == ast.ASTType.Program:
                first[0] = False
                return ast.Program(loc, name, [ast.Id(loc, p) for p in params])
            return stm.update(location=loc)

        self._parse(
            lambda cb: ast.parse_string(text, cb, logger=self._log),
            internal,
            rewrite,
        )

    def _parse(self, parse, internal: str | None, rewrite=None) -> None:
        """Parse with clingo's parser and feed the statements to the control."""
        self._check_usable()
        statements: list[ast.AST] = []
        scripts: list[ast.AST] = []

        def collect(stm: ast.AST) -> None:
            if rewrite is not None:
                stm = rewrite(stm)
            if stm.ast_type == ast.ASTType.Script and not self.allow_scripts:
                scripts.append(stm)
            elif stm.ast_type == ast.ASTType.Script:
                # (its code runs when the control is given it: a rebuild
                # would run it again, so this program is never rebuilt)
                self._has_scripts = True
                statements.append(stm)
            elif stm.ast_type in _DROPPED:
                return
            elif self._parameters is not None and is_parameter(stm):
                statements.extend(declaration_rules(stm))
            else:
                statements.append(stm)

        self._messages.clear()
        try:
            parse(collect)
        except RuntimeError as exc:
            raise self._error(KBSyntaxError, str(exc), internal) from None
        self._flush_warnings(internal)
        if scripts:
            loc = scripts[0].location.begin
            path, line, col = self._display(loc.filename, loc.line, loc.column)
            raise KnowledgeError(
                "#script blocks are not allowed in knowledge files",
                span=SourceSpan(path, line, col).in_characters(self._source_lines(path)),
                hint=_SCRIPT_HINT,
            )
        self._messages.clear()
        try:
            with ast.ProgramBuilder(self._ctl) as builder:
                for stm in statements:
                    builder.add(stm)
        except RuntimeError as exc:
            raise self._error(KBSyntaxError, str(exc), internal) from None
        self._flush_warnings(internal)
        if self._in_query:
            self._query_statements += len(statements)
        else:
            self._journal.append(("statements", statements))
            self._statements += len(statements)
            self._several = None

    def _check_usable(self) -> None:
        if self._broken is not None:
            raise KnowledgeError(
                "this program is unusable after an earlier grounding error",
                details=[self._broken.first_line()],
                hint="fix the error and load the knowledge base again "
                "(REPL: `:reload`)",
            )

    # ------------------------------------------------------------ diagnostics
    def _display(self, path: str, line: int, col: int) -> tuple[str, int, int]:
        source = self._sources.get(path)
        if source is None:
            return path, line, col
        if line == 1 and source.offset:
            col = max(1, col - source.offset)
        return source.label, line, col

    def _normalise(self, text: str, internal: str | None) -> str:
        """Rewrite private labels (and clingo's ``<string>``) to the caller's."""
        head = _LOCATION.match(text.split("\n", 1)[0])
        default = internal
        if head is not None and head["path"] in self._sources:
            default = head["path"]

        at_end = [False]

        def replace(match: re.Match[str]) -> str:
            path = match["path"]
            if path in ("<string>", "<block>"):
                if default is None:
                    return match.group(0)
                path = default
            source = self._sources.get(path)
            if source is None:
                return match.group(0)
            rest = match["rest"]
            if source.end is not None and rest.split(":", 1)[0] == str(source.end[0]):
                at_end[0] = True  # (the added period: where the text ended)
                return f"{source.label}:{source.end[1][0]}:{source.end[1][1]}"
            if source.offset:
                m = re.match(r"(\d+):(\d+)(?:-(\d+)(?::(\d+))?)?$", rest)
                assert m is not None
                line, col = int(m[1]), int(m[2])
                shift = source.offset if line == 1 else 0
                rest = f"{line}:{max(1, col - shift)}"
                if m[4] is not None:
                    end_line, end_col = int(m[3]), int(m[4])
                    end_shift = source.offset if end_line == 1 else 0
                    rest += f"-{end_line}:{max(1, end_col - end_shift)}"
                elif m[3] is not None:
                    rest += f"-{max(1, int(m[3]) - shift)}"
            return f"{source.label}:{rest}"

        out = _POSITION.sub(replace, text)
        if at_end[0]:  # (with or without clingo's "expecting ..." after it)
            out = re.sub(r"unexpected \.(?=,|$|\n)", "unexpected end of query", out, count=1)
        return out

    def _source_lines(self, path: str) -> list[str] | None:
        for source in self._sources.values():
            if source.label == path and source.text is not None:
                return source.text.split("\n")
        return file_lines(path)

    def _missing_period_hint(self, span: SourceSpan, message: str) -> str | None:
        """clingo reports a missing ``.`` on the *next* statement; say so."""
        if not message.startswith("syntax error"):
            return None
        lines = self._source_lines(span.path)
        if not lines:
            return None
        for number in range(span.line - 1, 0, -1):
            previous = lines[number - 1].split("%", 1)[0].rstrip()
            if previous:
                if not previous.endswith("."):
                    return (
                        f"line {number} does not end with `.`; "
                        "is a period missing there?"
                    )
                return None
        return None

    def _error(
        self, cls: type[KnowledgeError], fallback: str, internal: str | None
    ) -> KnowledgeError:
        errors = [
            self._normalise(text, internal)
            for code, text in self._messages
            if parse_message(text)[1] == "error"
        ]
        self._messages.clear()
        if not errors:
            errors = [self._normalise(fallback, internal)]
        first, *others = [self._diagnostic(cls, text) for text in errors]
        return cls(first.message, span=first.span, details=first.details, notes=first.notes,
                   hint=first.hint, also=others)

    def _diagnostic(self, cls: type[KnowledgeError], text: str) -> KnowledgeError:
        """One of clingo's error messages (already normalised) as a kbsdm error."""
        span, _, message, details, notes = parse_message(text)
        span, details, notes = as_the_author_sees(span, message, details, notes,
                                                  self._source_lines)
        message, details = _clip(message), [_clip(d) for d in details]
        if message == "python support not available":
            message = "#script blocks are not allowed in knowledge files"
        hint = None if span is None else (
            decimal_hint(self._source_lines(span.path), span, message)
            or self._missing_period_hint(span, message))
        return cls(message, span=span, details=details, notes=notes, hint=hint)

    def _flush_warnings(self, internal: str | None = None) -> None:
        for _, text in self._messages:
            span, kind, message, details, _ = parse_message(
                self._normalise(text, internal)
            )
            if kind == "error":
                continue
            if span is not None:
                span = span.in_characters(self._source_lines(span.path))
            line = (f"{span}: " if span else "") + "warning: " + _clip(message)
            if details:
                line += " " + " ".join(_clip(d) for d in details)
            if line in self.warnings:  # clingo's parser and builder both report some
                continue
            self.warnings.append(line)
            warnings.warn(line, EngineWarning, stacklevel=4)
        self._messages.clear()

    # -------------------------------------------------------------- grounding
    def ground(
        self, parts: Sequence[tuple[str, Sequence[object]]] = (("base", ()),)
    ) -> None:
        """Ground program parts (multi-shot: each part once per parameter tuple).

        Parameters
        ----------
        parts
            ``(name, args)`` pairs; args are clingo symbols, ints or strings
            (strings are parsed as terms).

        Raises
        ------
        KBGroundingError
            Unsafe variables and other grounding errors, located.
        """
        self._check_usable()
        ground_parts = [(name, [_to_symbol(a) for a in args]) for name, args in parts]
        # Inner locations of added text say `<string>`; blame the latest text
        # added to one of the parts being grounded.
        internal = None
        for name, _ in parts:
            candidate = self._part_sources.get(name)
            if candidate is not None and (
                internal is None or _order(candidate) > _order(internal)
            ):
                internal = candidate
        self._messages.clear()
        started = time.process_time()
        try:
            _ground_interruptibly(self._ctl, ground_parts)
        except RuntimeError as exc:
            # clingo's control is in an undefined state after a failed ground.
            self._broken = self._error(KBGroundingError, str(exc), internal)
            raise self._broken from None
        except KeyboardInterrupt:
            self._broken = KnowledgeError(
                "grounding was interrupted (Ctrl-C); the grounder runs on in the "
                "background until it ends, clingo cannot stop it")
            raise
        if not self._in_query:
            self._journal.append(("ground", ground_parts))
            self._build_seconds += time.process_time() - started
            self._several = None
        self._flush_warnings(internal)
        if any(name == "base" for name, _ in parts):
            self._grounded = True
            self._check_parameters()

    def _check_parameters(self) -> None:
        """Refuse parameter values set that the program does not declare."""
        if not self._parameters:
            return
        declared = [
            a.symbol.arguments[0] for a in self._ctl.symbolic_atoms.by_signature(DECL, 1)
        ]
        problems = parameter_problems(declared, self._parameters)
        if problems:
            first, *rest = problems
            if rest:
                first.details = (*first.details, *(p.first_line() for p in rest))
            self._broken = first
            raise first

    def _ensure_grounded(self) -> None:
        if not self._grounded:
            self.ground()

    # ---------------------------------------------------------------- solving
    def _solve(self, mode: str, limit: int) -> list[list[clingo.Symbol]]:
        """Run the solver; return the models (for brave/cautious: the last).

        With optimization statements (``#minimize``, ``#maximize``, weak
        constraints ``:~``) only the optimal answer sets count: clingo runs
        with ``opt-mode=optN``, which first finds the optimum and then
        enumerates every optimal model (for brave/cautious: refines the
        consequences over them); the models it meets before the optimum is
        proven are dropped.  (With clingo's default ``opt`` mode the
        consequences were those of the models met while optimizing, which
        depend on the enumeration order.)
        """
        self._check_usable()
        self._ensure_grounded()
        config = self._ctl.configuration.solve
        config.enum_mode = mode  # type: ignore[union-attr]
        config.opt_mode = "optN"  # type: ignore[union-attr]
        config.models = "0"  # type: ignore[union-attr]
        models: list[list[clingo.Symbol]] = []

        def on_model(model: clingo.Model) -> bool:
            self.optimizes = bool(model.cost)
            if model.cost and not model.optimality_proven:
                return True  # (met while optimizing: not known to be optimal)
            models.append(
                [
                    s
                    for s in model.symbols(atoms=True)
                    if not s.name.startswith(_PRIVATE)
                ]
                if mode == "auto"
                else list(model.symbols(atoms=True))
            )
            return not (mode == "auto" and limit and len(models) >= limit)

        self._run_solver(on_model)
        return models

    def _count_models(self, limit: int) -> int:
        """How many answer sets (optimal ones, with optimization statements)
        the program has, counting up to ``limit``: as :meth:`_solve` with
        ``auto``, but no model's atoms are read (on a large knowledge base
        building them cost as much as the query itself).
        """
        self._check_usable()
        self._ensure_grounded()
        config = self._ctl.configuration.solve
        config.enum_mode = "auto"  # type: ignore[union-attr]
        config.opt_mode = "optN"  # type: ignore[union-attr]
        config.models = "0"  # type: ignore[union-attr]
        count = [0]

        def on_model(model: clingo.Model) -> bool:
            self.optimizes = bool(model.cost)
            if model.cost and not model.optimality_proven:
                return True  # (met while optimizing: not known to be optimal)
            count[0] += 1
            return count[0] < limit

        self._run_solver(on_model)
        return count[0]

    def _run_solver(self, on_model: Callable[[clingo.Model], bool]) -> None:
        self._messages.clear()
        with self._lock:
            handle = self._ctl.solve(on_model=on_model, async_=True)
            try:
                while not handle.wait(0.05):
                    pass
            except KeyboardInterrupt:
                _cancel(handle)
                raise
            finally:
                handle.get()
        self._flush_warnings()

    def answer_sets(self, limit: int = 0) -> list[frozenset[clingo.Symbol]]:
        """The answer sets (all atoms of each), at most ``limit`` (0 = all).

        With optimization statements, the optimal answer sets only.  An
        inconsistent program has none: the result is ``[]``.
        """
        return [frozenset(m) for m in self._solve("auto", limit)]

    def several_answer_sets(self) -> bool:
        """Whether the program has two answer sets or more (optimal ones, with
        optimization statements; then :attr:`optimizes` is true).

        Found by looking for two answer sets (counted, their atoms not
        read), once until the program changes (text added, a grounding, an
        external set): a query does not change it, since it only adds a rule
        for an atom of its own.
        """
        if self._several is None:
            self._several = self._count_models(2) > 1
        return self._several

    def _consequences(self, mode: str) -> list[clingo.Symbol]:
        if mode not in ("brave", "cautious"):
            raise UnknownName(
                f"unknown query mode `{mode}`", hint="use `cautious` or `brave`"
            )
        models = self._solve(mode, 0)
        if not models:
            raise KnowledgeError(
                "the knowledge base has no answer set",
                hint="its constraints cannot all hold; check the facts asserted "
                "at run time and the integrity constraints",
            )
        return models[-1]

    def brave(self) -> frozenset[clingo.Symbol]:
        """Atoms true in at least one answer set (optimal one, with optimization
        statements: see :meth:`_solve`).

        Raises
        ------
        KnowledgeError
            If the program has no answer set.
        """
        return frozenset(
            s for s in self._consequences("brave") if not s.name.startswith(_PRIVATE)
        )

    def cautious(self) -> frozenset[clingo.Symbol]:
        """Atoms true in every answer set (every optimal one, with optimization
        statements: see :meth:`_solve`).

        Raises
        ------
        KnowledgeError
            If the program has no answer set.
        """
        return frozenset(
            s for s in self._consequences("cautious") if not s.name.startswith(_PRIVATE)
        )

    def atoms(
        self, name: str, arity: int, *, mode: str = "cautious"
    ) -> list[clingo.Symbol]:
        """The atoms ``name/arity`` among the cautious (or brave) consequences."""
        return sorted(
            s
            for s in self._consequences(mode)
            if s.type == clingo.SymbolType.Function
            and s.name == name
            and len(s.arguments) == arity
        )

    def query(
        self, pattern: str, *, mode: str = "cautious"
    ) -> list[dict[str, clingo.Symbol]]:
        """Answer a conjunctive query such as ``item(X)`` or ``item(X), not p(X)``.

        The query is a rule body; it is grounded as a fresh program part (so
        earlier queries never change the answer sets) and its variables are
        reported per answer.

        Parameters
        ----------
        pattern
            A rule body; a leading ``?-`` and a final ``.`` are allowed.
        mode
            ``cautious``: answers true in every answer set; ``brave``: in some.
            With optimization statements (``#minimize``, ``:~``): in every /
            some optimal answer set.

        Returns
        -------
        list of dict
            One binding ``{variable: symbol}`` per answer, sorted; for a query
            without variables ``[{}]`` when it holds and ``[]`` when it does not.

        Raises
        ------
        KBSyntaxError, KBGroundingError
            The query does not parse or is unsafe (located as ``<query>:1:col``).
        KnowledgeError
            The program has no answer set.
        """
        # (a trailing `% comment` goes first, so that a period before it is seen)
        body = _without_line_comments(pattern).rstrip()
        if body.endswith("."):
            body = body[:-1].rstrip()
        # Columns in diagnostics count from the start of `pattern` as typed.
        lead = len(body) - len(body.lstrip())
        body = body.lstrip()
        if body.startswith("?-"):
            lead += 2 + len(body[2:]) - len(body[2:].lstrip())
            body = body[2:].lstrip()
        if not body:
            raise KBSyntaxError("empty query", hint="write a query such as `item(X)`")
        variables = self.query_variables(body, lead)
        self._ensure_grounded()
        self._counter += 1
        name = f"{_PRIVATE}q{self._counter}"
        head = f"{name}({', '.join(variables)})" if variables else name
        prefix = f"{head} :- "
        _check_query_safety(f"{prefix}{body}\n.", body, lead)
        if (
            self._query_overhead > self._build_seconds * self._rebuild_factor
            and self._broken is None
            and not self._has_scripts
        ):
            self._rebuild()
        earlier = self._query_statements
        self._in_query = True
        try:
            self._add(
                f"{prefix}{body}\n.",
                name=name,
                params=(),
                label="<query>",
                offset=len(prefix) - lead,
            )
            started = time.process_time()
            self.ground([(name, ())])
        finally:
            self._in_query = False
        if earlier:
            # (clingo goes over every statement it holds in each grounding:
            # the share of the earlier queries' statements in this one's time)
            seconds = time.process_time() - started
            self._query_overhead += seconds * earlier / (self._statements + earlier)
        answers = [
            dict(zip(variables, s.arguments, strict=True))
            for s in self._consequences(mode)
            if s.name == name
        ]
        return sorted(answers, key=lambda b: [b[v] for v in variables])

    def _rebuild(self) -> None:
        """Replace the control by a new one built from the journal: the same
        statements, groundings and external values, without the queries.

        Each query grounds a part of its own on the one control, and clingo
        keeps every statement it was given and goes over all of them at every
        grounding, so each query made the next ones slower (a batch of 3000
        queries took minutes, QA 17 finding 13).  A query rebuilds the
        control first when the time the earlier queries' statements are
        estimated to have cost since the last build exceeds what a build
        takes: the cost per query then stays bounded.  The statements are
        replayed as parsed (a file edited since is not read again), and the
        answers are the same, since a query only adds a rule for an atom of
        its own.

        A program given a ``#script`` block (with ``allow_scripts``) is never
        rebuilt: the script's code runs when a control is given it, so a
        replay would run it again (its side effects repeated, its
        ``@``-functions reading files that may have changed since); its
        queries accumulate as before.  A replay that fails (it should not: it
        ran before) keeps the old control, and the next rebuild waits for
        twice the overhead (the estimate starts again from zero); one that
        Ctrl-C stops keeps the old control and the interrupt goes on to the
        caller.
        """
        started = time.process_time()
        ctl = self._new_control()
        self._messages.clear()
        try:
            for entry in self._journal:
                kind = entry[0]
                if kind == "text":
                    ctl.add(entry[1], [], entry[2])
                elif kind == "statements":
                    with ast.ProgramBuilder(ctl) as builder:
                        for stm in entry[1]:
                            builder.add(stm)
                elif kind == "ground":
                    _ground_interruptibly(ctl, entry[1])
                elif kind == "assign":
                    ctl.assign_external(entry[1], entry[2])
                else:
                    ctl.release_external(entry[1])
        except RuntimeError:
            # (not asked again at every later query: the estimate starts
            # again, and the next try needs twice the overhead)
            self._query_overhead = 0.0
            self._rebuild_factor *= 2
            self.failed_rebuilds += 1
            return
        finally:
            self._messages.clear()  # (reported when the journal was made)
        self._ctl = ctl
        self._build_seconds = time.process_time() - started
        self._query_statements = 0
        self._query_overhead = 0.0
        self.rebuilds += 1

    def query_variables(self, body: str, lead: int = 0) -> list[str]:
        """The global variables of a query body, in order of appearance.

        Raises
        ------
        KBSyntaxError
            The body does not parse.
        """
        check_text(body, "<query>", column=lead)
        found: list[str] = []
        statements: list[ast.AST] = []
        prefix = ":- "
        self._counter += 1
        internal = f"<kbsdm:{self._counter}>"
        body_lines = body.split("\n")
        end_col = (lead if len(body_lines) == 1 else 0) + len(body_lines[-1]) + 1
        self._sources[internal] = _Source(
            "<query>", prefix + body + "\n.", len(prefix) - lead,
            end=(len(body_lines) + 1, (len(body_lines), end_col)),
        )
        self._messages.clear()
        try:
            ast.parse_string(prefix + body + "\n.", statements.append, logger=self._log)
        except RuntimeError as exc:
            raise self._error(KBSyntaxError, str(exc), internal) from None
        self._messages.clear()
        rules = [s for s in statements if s.ast_type != ast.ASTType.Program]
        if len(rules) > 1:
            # (`p(X). p(3)` added the fact p(3), and `p(X). :- p(1)` a constraint,
            # to every later query of the session)
            begin = rules[1].location.begin
            col = begin.column - len(prefix) + lead if begin.line == 1 else begin.column
            raise KBSyntaxError(
                "a query is one rule body: text after its `.`",
                span=SourceSpan("<query>", begin.line, max(col, 1)),
                hint="ask one query at a time; add facts with `:assert` in the REPL "
                "or in a knowledge file",
            )
        aggregates = {ast.ASTType.BodyAggregate, ast.ASTType.Aggregate}
        local = {ast.ASTType.ConditionalLiteral, ast.ASTType.TheoryAtom}
        # (a stack, not recursion: a term nested a thousand deep is read as a file would be)
        stack: list[ast.AST] = list(reversed(rules))
        while stack:
            node = stack.pop()
            if node.ast_type in local:
                continue
            if node.ast_type in aggregates:  # only the guards are global
                guards = (node.left_guard, node.right_guard)
                stack.extend(g for g in reversed(guards) if g is not None)
                continue
            if node.ast_type == ast.ASTType.Variable:
                if not node.name.startswith("_") and node.name not in found:
                    found.append(node.name)
                continue
            children: list[ast.AST] = []
            for key in node.child_keys:
                child = getattr(node, key)
                if isinstance(child, ast.AST):
                    children.append(child)
                elif child is not None and not isinstance(child, (str, int)):
                    children.extend(item for item in child if isinstance(item, ast.AST))
            stack.extend(reversed(children))
        return found

    # --------------------------------------------------------------- externals
    def _external(self, atom: str | clingo.Symbol) -> clingo.Symbol:
        self._ensure_grounded()
        symbol = parse_atom(atom)
        found = self._ctl.symbolic_atoms[symbol]
        if found is None or not found.is_external:
            raise UnknownName(
                f"`{symbol}` is not an external atom of the knowledge base",
                hint=f"declare it with `#external {symbol}.` to set it at run time",
            )
        return symbol

    def is_external(self, atom: str | clingo.Symbol) -> bool:
        """Whether ``atom`` is a declared (and not released) ``#external``."""
        self._ensure_grounded()
        found = self._ctl.symbolic_atoms[parse_atom(atom)]
        return found is not None and found.is_external

    def assign_external(self, atom: str | clingo.Symbol, value: bool | None) -> None:
        """Set a run-time fact: True, False, or None (free: both are possible).

        No grounding happens; the next solve sees the new value.

        Raises
        ------
        UnknownName
            ``atom`` is not declared ``#external`` in the program.
        """
        symbol = self._external(atom)
        self._ctl.assign_external(symbol, value)
        self._journal.append(("assign", symbol, value))
        self._several = None

    def release_external(self, atom: str | clingo.Symbol) -> None:
        """Make an external atom permanently false (it can never be set again)."""
        symbol = self._external(atom)
        self._ctl.release_external(symbol)
        self._journal.append(("release", symbol))
        self._several = None

    # -------------------------------------------------------------- inspection
    def facts(
        self, name: str | None = None, arity: int | None = None
    ) -> list[clingo.Symbol]:
        """Ground atoms that are facts after grounding (no solving), sorted."""
        self._ensure_grounded()
        atoms = self._ctl.symbolic_atoms
        selected = (
            atoms.by_signature(name, arity)
            if name is not None and arity is not None
            else iter(atoms)
        )
        return sorted(
            a.symbol
            for a in selected
            if a.is_fact
            and not a.symbol.name.startswith(_PRIVATE)
            and (name is None or a.symbol.name == name)
        )

    def signatures(self) -> list[tuple[str, int]]:
        """The predicate signatures of the grounded program, sorted."""
        self._ensure_grounded()
        return sorted(
            {
                (n, a)
                for n, a, _ in self._ctl.symbolic_atoms.signatures
                if not n.startswith(_PRIVATE)
            }
        )


#: the end flags of groundings left running after Ctrl-C (see :func:`_ground_interruptibly`)
_LEFT_RUNNING: list[threading.Event] = []


def grounding_in_background() -> bool:
    """Whether an interrupted grounding still runs (see :func:`_ground_interruptibly`).

    A process must then end with ``os._exit``: a normal exit tears clingo's
    library down under the grounder, which crashes (a segmentation fault).
    """
    return any(not done.is_set() for done in _LEFT_RUNNING)


def _without_line_comments(text: str) -> str:
    """``text`` with its ``% ...`` line comments cut, read with clingo's lexer
    (:data:`_TOKEN`: not inside a string; block comments ``%* ... *%``, which
    nest, are kept whole)."""
    if "%" not in text:
        return text
    kept: list[str] = []
    pos = 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        assert match is not None  # `other` matches any character
        kind, start, pos = match.lastgroup, match.start(), match.end()
        if kind == "block":
            pos = _skip_block_comment(text, pos)
        if kind != "comment":
            kept.append(text[start:pos])
    return "".join(kept)


def _ground_interruptibly(ctl: clingo.Control, parts: list[tuple[str, list[clingo.Symbol]]]) -> None:
    """``ctl.ground(parts)``, with Ctrl-C heard while it runs.

    Python runs its Ctrl-C handler only between its own steps, so during one
    long call into clingo's grounder (minutes on a large program) Ctrl-C
    would wait for the grounder.  The grounder runs in a helper thread
    (clingo releases the interpreter while it works) and this thread waits
    for it, so KeyboardInterrupt is raised here at once.  Clingo has no way
    to stop a grounding: the helper then runs on to its end, with the
    control left to it (the caller marks it unusable), and the program's
    entry ends the process past it (:func:`grounding_in_background`).
    (The wait is on an event, not ``Thread.join``: a join that Ctrl-C
    interrupts may mark the thread as ended while it still runs.)
    """
    failed: list[BaseException] = []
    done = threading.Event()

    def run() -> None:
        try:
            ctl.ground(parts)
        except BaseException as exc:  # (raised in the caller's thread below)
            failed.append(exc)
        finally:
            done.set()

    threading.Thread(target=run, name="kbsdm-ground", daemon=True).start()
    try:
        while not done.wait(0.05):
            pass
    except KeyboardInterrupt:
        _LEFT_RUNNING[:] = [d for d in _LEFT_RUNNING if not d.is_set()] + [done]
        raise
    if failed:
        raise failed[0]


def _cancel(handle: clingo.SolveHandle) -> None:
    """Stop an asynchronous search for good.

    A cancel that reaches clingo before its search thread is running may be
    dropped (clasp interrupts only a running search), and the search would
    then run to its end, minutes on a hard program; so the request is
    repeated until the handle reports the search finished. A second Ctrl-C
    while waiting is absorbed: the search is stopping anyway.
    """
    while True:
        try:
            handle.cancel()
            if handle.wait(0.05):
                return
        except KeyboardInterrupt:
            continue


def _order(internal: str) -> int:
    return int(internal[len("<kbsdm:") : -1])


def _check_query_safety(rule: str, body: str, lead: int = 0) -> None:
    """Ground the query rule alone, so an unsafe query never reaches (and
    breaks) the long-lived control.  Safety is syntactic: no facts needed.

    The rule is checked with ``#false`` added to its body: clingo checks its
    safety as before and then drops it without instantiating it, where the
    rule alone could take as long as the query itself (``X = 1..700, Y =
    1..700, ...``: 40 s here, before the query's own grounding).  (``;``
    ends a conditional literal's condition, where ``,`` would extend it.)
    """
    messages: list[str] = []
    scratch = clingo.Control(logger=lambda _c, m: messages.append(m), message_limit=100)
    try:
        scratch.add("base", [], f"{rule.removesuffix('.')}; #false.")
        scratch.ground([("base", [])])
    except RuntimeError:
        unsafe: list[str] = []
        for text in messages:
            for note in parse_message(text)[4]:
                m = re.match(r"'(.+)' is unsafe$", note.message)
                if m and m[1] not in unsafe:
                    unsafe.append(m[1])
        if not unsafe:
            _, _, message, details, _ = parse_message(
                messages[0] if messages else "error: the query cannot be grounded"
            )
            raise KBGroundingError(message, details=details) from None
        notes = []
        for name in unsafe:
            m = re.search(
                rf"(?<![A-Za-z0-9_']){re.escape(name)}(?![A-Za-z0-9_'])", body
            )
            col = (m.start() if m else 0) + 1 + lead
            notes.append(
                Note(
                    f"'{name}' is unsafe",
                    SourceSpan("<query>", 1, col, None, col + len(name)),
                )
            )
        raise KBGroundingError(
            "unsafe variables in:",
            span=SourceSpan("<query>", 1, 1 + lead, None, len(body) + 1 + lead),
            details=[body + "."],
            notes=notes,
            hint="every variable must occur in a positive body literal",
        ) from None


def _to_symbol(value: object) -> clingo.Symbol:
    if isinstance(value, clingo.Symbol):
        return value
    if isinstance(value, bool):
        raise TypeError("booleans are not program parameters")
    if isinstance(value, int):
        return clingo.Number(value)
    if isinstance(value, str):
        check_text(value, "<term>")
        return clingo.parse_term(value)
    raise TypeError(f"cannot use {value!r} as a program parameter")


def parse_atom(atom: str | clingo.Symbol) -> clingo.Symbol:
    """A ground atom from text such as ``at(alice, office).``

    Raises
    ------
    KBSyntaxError
        A character or integer clingo cannot read (:func:`check_text`).
    EngineError
        The text is not a ground atom.
    """
    if isinstance(atom, clingo.Symbol):
        return atom
    text = atom.strip().rstrip(".").strip()
    check_text(text, "<atom>")
    try:
        symbol = clingo.parse_term(text, logger=lambda *_: None)
    except RuntimeError:
        raise EngineError(
            f"`{text}` is not a ground atom",
            hint="write a ground atom such as `at(alice, office)`",
        ) from None
    if symbol.type != clingo.SymbolType.Function or not symbol.name:
        raise EngineError(f"`{text}` is not a ground atom")
    return symbol
