"""Exact numbers written in knowledge files.

clingo has integers only, so the model vocabulary writes a probability,
reward or discount as one of

* a string holding a decimal or a rational: ``"0.85"``, ``"17/20"``, ``"-1.5"``;
* a clingo integer: ``1``, ``-100``;
* an integer pair ``(N, D)`` meaning ``N/D`` (handy when a rule computes it).

Each is read exactly with :class:`fractions.Fraction`; floats appear only when
the tensors are filled.
"""

from __future__ import annotations

import re
import sys
from fractions import Fraction

import clingo

__all__ = ["MAX_EXPONENT", "check_float", "parse_number"]

#: The largest decimal exponent a number string may have (``"1e4000"``).  Far
#: beyond float range either way, and building ``10**exponent`` exactly for a
#: larger one would take very long.
MAX_EXPONENT = 4000

_EXPONENT = re.compile(r"[eE]\s*([+-]?\d+)")


def parse_number(term: clingo.Symbol) -> Fraction | None:
    """The exact value of a number term, or None when it is not one.

    Examples
    --------
    >>> import clingo
    >>> parse_number(clingo.String("17/20")), parse_number(clingo.Number(-3))
    (Fraction(17, 20), Fraction(-3, 1))
    >>> parse_number(clingo.parse_term("(1,3)"))
    Fraction(1, 3)
    >>> parse_number(clingo.String("0.8.5")) is None
    True

    Raises
    ------
    OverflowError
        A string's exponent is beyond :data:`MAX_EXPONENT`.
    """
    if term.type == clingo.SymbolType.Number:
        return Fraction(term.number)
    if term.type == clingo.SymbolType.String:
        text = term.string.strip()
        if not text or any(c not in "0123456789+-./eE " for c in text):
            return None
        exponent = _EXPONENT.search(text)
        if exponent is not None and abs(int(exponent[1])) > MAX_EXPONENT:
            raise OverflowError(f"exponent {exponent[1]} is beyond {MAX_EXPONENT}")
        try:
            return Fraction(text)
        except (ValueError, ZeroDivisionError):
            return None
    if (
        term.type == clingo.SymbolType.Function
        and term.name == ""
        and len(term.arguments) == 2
        and all(a.type == clingo.SymbolType.Number for a in term.arguments)
    ):
        num, den = (a.number for a in term.arguments)
        return None if den == 0 else Fraction(num, den)
    return None


def check_float(value: Fraction) -> float:
    """``value`` as a float, which the tensors hold.

    Raises
    ------
    OverflowError
        ``|value|`` is beyond the largest float (about 1.8e308): ``float()``
        would fail, and an infinite reward would poison every value.

    Examples
    --------
    >>> check_float(Fraction(-3, 2))
    -1.5
    >>> check_float(Fraction(10) ** 400)
    Traceback (most recent call last):
    ...
    OverflowError: the number is out of range for a float
    """
    if abs(value) > sys.float_info.max:
        raise OverflowError("the number is out of range for a float")
    return float(value)
