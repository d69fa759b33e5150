"""Errors cross process boundaries intact (parallel solves raise them in the parent)."""

from __future__ import annotations

import pickle

import pytest

from domains.objects.data import MPIDataError
from engine.errors import (
    EngineError,
    KBSyntaxError,
    ModelError,
    Note,
    SourceSpan,
    UnknownName,
)


@pytest.mark.parametrize("error", [
    EngineError("bad thing", span=SourceSpan("kb/a.lp", 3, 2, None, 9), details=["x = 1"],
                notes=[Note("first here", SourceSpan("kb/b.lp", 1))], hint="fix it"),
    KBSyntaxError("unexpected `.`", span=SourceSpan("m.lp", 7, 1)),
    UnknownName("unknown solver `sarsp`", hint="Did you mean `sarsop`?"),
    ModelError("rows do not sum to 1"),
    MPIDataError("cut file"),
])
def test_pickled_errors_keep_type_text_and_fields(error: EngineError) -> None:
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error) and back.args == error.args
    assert (back.message, back.span, back.details, back.notes, back.hint) == (
        error.message, error.span, error.details, error.notes, error.hint)
    # (Exception's own pickling re-ran __init__ with the rendered text:
    # "error: error: bad thing", the span and hint folded into the message)
    assert back.first_line() == error.first_line()
