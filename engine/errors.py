"""The error tree of kbsdm and the diagnostic format every error is rendered in.

Every error that can be blamed on user input (a knowledge file, a model file, a
command-line argument) is an :class:`EngineError`.  Errors that come from a
knowledge file carry a :class:`SourceSpan` and render in the GNU / gringo form::

    kb/dialog/model.lp:14:1-42: error: observation probabilities do not sum to 1
      action `ask(item)`, next state `item=coffee, recipient=alice`: sum = 1.15
    kb/dialog/model.lp:15:1: note: second rule for the same value

Only the CLI and the REPL print these; library code raises them.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

__all__ = [
    "EngineError",
    "EngineWarning",
    "ImpossibleObservation",
    "KBContractError",
    "KBGroundingError",
    "KBSyntaxError",
    "KnowledgeError",
    "ModelError",
    "Note",
    "SolverError",
    "SourceSpan",
    "UnknownModelName",
    "UnknownName",
    "did_you_mean",
]


@dataclass(frozen=True, slots=True)
class SourceSpan:
    """A location in a knowledge or model file (1-based lines and columns).

    ``str(span)`` is the GNU form editors jump to: ``path:line:col`` or
    ``path:line:col-endcol`` or ``path:line:col-endline:endcol``.
    A column of 0 means "whole line" and is left out (``path:line``).
    """

    path: str
    line: int
    column: int = 0
    end_line: int | None = None
    end_column: int | None = None

    def __str__(self) -> str:
        text = f"{self.path}:{self.line}"
        if self.column:
            text += f":{self.column}"
            if self.end_column is not None:
                if self.end_line is None or self.end_line == self.line:
                    text += f"-{self.end_column}"
                else:
                    text += f"-{self.end_line}:{self.end_column}"
        return text

    def in_characters(self, lines: Sequence[str] | None) -> SourceSpan:
        """This span with clingo's columns, which count UTF-8 bytes, counted in characters.

        Editors (and kbsdm's own checks) count characters: on a line with
        ``"ééé"`` before the error clingo's column is three too far.
        ``lines``: the text clingo read, split at ``\\n`` (None: unchanged).
        """
        if lines is None:
            return self
        column = _character_column(lines, self.line, self.column)
        end = self.end_column
        if end is not None:
            end = _character_column(lines, self.end_line or self.line, end)
        if column == self.column and end == self.end_column:
            return self
        return SourceSpan(self.path, self.line, column, self.end_line, end)


def _character_column(lines: Sequence[str], line: int, column: int) -> int:
    """The 1-based character column of clingo's 1-based byte ``column`` on ``line``."""
    if column <= 1 or not 0 < line <= len(lines) or lines[line - 1].isascii():
        return column
    # (a byte inside a character counts as that character: inclusive ends)
    return len(lines[line - 1].encode("utf-8")[: column - 1].decode("utf-8", "ignore")) + 1


@dataclass(frozen=True, slots=True)
class Note:
    """A related location shown under an error as a ``note:`` line."""

    message: str
    span: SourceSpan | None = None

    def render(self) -> str:
        prefix = f"{self.span}: " if self.span is not None else ""
        return f"{prefix}note: {self.message}"

    def in_characters(self, lines: Sequence[str] | None) -> Note:
        """This note with its span's columns in characters (:meth:`SourceSpan.in_characters`)."""
        if self.span is None or lines is None:
            return self
        return Note(self.message, self.span.in_characters(lines))


class EngineError(Exception):
    """Root of every error that can be blamed on user input (files, arguments).

    Parameters
    ----------
    message
        Lowercase, no final period; the first line of the diagnostic.
    span
        Where in a file the problem was detected, if it came from a file.
    details
        Extra lines, printed indented by two spaces.
    notes
        Related locations (``note:`` lines).
    hint
        At most one suggestion (``hint:`` line).
    also
        Further errors found at the same time (clingo reports every unsafe
        rule of a file at once), each rendered in full after this one.
    """

    def __init__(
        self,
        message: str,
        *,
        span: SourceSpan | None = None,
        details: Sequence[str] = (),
        notes: Sequence[Note] = (),
        hint: str | None = None,
        also: Sequence[EngineError] = (),
    ) -> None:
        self.message = message
        self.span = span
        self.details = tuple(details)
        self.notes = tuple(notes)
        self.hint = hint
        self.also = tuple(also)
        super().__init__(self.render())

    def first_line(self) -> str:
        """The one-line form: ``path:line:col: error: message``."""
        prefix = f"{self.span}: " if self.span is not None else ""
        return f"{prefix}error: {self.message}"

    def render(self) -> str:
        """The full diagnostic, one line per detail, note and hint."""
        lines = [self.first_line()]
        lines += [f"  {d}" for d in self.details]
        lines += [n.render() for n in self.notes]
        if self.hint:
            lines.append(f"hint: {self.hint}")
        lines += [other.render() for other in getattr(self, "also", ())]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.render()

    def __reduce__(self) -> tuple:
        # Exception pickles ``args`` (the rendered text) and calls ``__init__``
        # with it; an error raised in a worker process (parallel solves) must
        # arrive with its message, span, notes and hint as they were.
        return (_rebuild_error, (type(self), self.__dict__.copy()))


def _rebuild_error(cls: type[EngineError], state: dict) -> EngineError:
    """An :class:`EngineError` (of any subclass) from its pickled attributes."""
    error = cls.__new__(cls)
    error.__dict__.update(state)
    Exception.__init__(error, error.render())
    return error


class KnowledgeError(EngineError):
    """A problem in a knowledge file (ASP ``.lp`` or P-log ``.plog``)."""


class KBSyntaxError(KnowledgeError):
    """A knowledge file does not parse (relayed from clingo or the P-log parser)."""


class KBGroundingError(KnowledgeError):
    """Grounding failed: unsafe variables, non-ground query, unknown sort."""


class KBContractError(KnowledgeError):
    """A reserved predicate of the model vocabulary is missing or misused."""


class ModelError(EngineError, ValueError):
    """A model is not a valid POMDP: shapes, non-stochastic rows, empty spaces."""


class ImpossibleObservation(EngineError):
    """The observation has probability zero under the belief and action."""


class UnknownName(EngineError, KeyError):
    """An unknown factor, value, action, sort, solver or domain name."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.render()


class UnknownModelName(UnknownName, ModelError):
    """An unknown state, action, observation, variable or value in a model file.

    Both an :class:`UnknownName` and a :class:`ModelError` (a file naming
    what it never declared is malformed), so ``except ModelError`` around
    :func:`engine.formats.load_model` catches every problem of the file.
    """


class SolverError(EngineError):
    """A solver could not run on the given model or settings."""


class EngineWarning(UserWarning):
    """A recoverable oddity in a model or knowledge base."""


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    """Return ``"Did you mean `x`?"`` for the closest candidate, or None."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"Did you mean `{close[0]}`?" if close else None


@dataclass(frozen=True)
class Diagnostics:
    """Several problems found in one pass (``kbsdm check`` reports them all)."""

    errors: tuple[EngineError, ...] = field(default_factory=tuple)

    def __bool__(self) -> bool:
        return bool(self.errors)

    def render(self) -> str:
        return "\n".join(e.render() for e in self.errors)
