"""Cassandra ``.pomdp`` files (pomdp-solve, SARSOP, zmdp): reader and writer.

Accepted input
--------------
The preamble (``discount:``, ``values: reward|cost``, ``states:``,
``actions:``, ``observations:`` -- a count or a list of names -- and an
optional ``start``), then ``T:``, ``O:``, ``R:`` and zmdp's ``E:`` lines in
any order, each in every form of the format:

* entries ``T: a : s : s' p``, rows ``T: a : s`` + S numbers (or
  ``uniform``, ``reset``), matrices ``T: a`` + S×S numbers (or ``uniform``,
  ``identity``); the same for ``O:`` (``O: a : s' : o p``, ...);
* ``R: a : s : s' : o r``, ``R: a : s : s'`` + O numbers, ``R: a : s`` +
  S×O numbers; the reward kept is the expectation
  ``R[a, s] = sum_{s', o} T[a][s, s'] Z[a][s', o] r(a, s, s', o)``;
* ``*`` for any action, state or observation, and an index in place of a
  name (numbered elements get the labels ``"0"``, ``"1"``, ...).  A count
  (``states: 3``) is a whole number written in digits and a name is a letter,
  then letters, digits, ``_`` or ``-``, as the format says: ``states: 1e3``,
  ``2.0``, ``0x2`` or ``-3`` and ``actions: 2.5`` are errors at their
  declaration (they were read as one element named so, and a later line was
  blamed);
* ``start: p1 ... pS``, ``start: uniform``, ``start: <state>``,
  ``start include: ...`` / ``start exclude: ...`` (uniform over the listed /
  the other states), and the non-standard ``start: s1 s2 ...`` (a list of
  state names, as in R's pomdp package): uniform over them, the same as
  ``start include:``.  Numbers are always a probability vector: a list of
  numbers that is not S long is an error (``start: 0 1`` with three states
  could mean either), which suggests ``start include:``;
* zmdp's ``E: s ...`` (terminal states).  A terminal state is absorbing with
  zero reward in :class:`~engine.model.POMDP`, which is how zmdp treats it
  (the episode ends there), so the reader replaces the terminal states'
  transition rows by self-loops and their rewards by 0.

When several statements give the same entry, the last one wins (as in
pomdp-solve).  Each statement must start on a new line (pomdp-solve and
pomdpsol also read two on one line; kbsdm's error for such a line says that it
reads one statement per line); a statement's numbers may continue on the
following lines.  Rows and the start vector that miss 1
by at most :data:`~engine.formats._common.READ_TOL` are rescaled to sum to 1.

Errors are :class:`~engine.errors.ModelError` (an unknown name:
:class:`~engine.errors.UnknownModelName`, also an ``UnknownName``) with the file and line of the statement
that is wrong: ``Tiger.pomdp:12: error: unknown state `tiger-lft```.

Output
------
:func:`write_pomdp` writes every nonzero of T and Z as an entry line and each
nonzero ``R[a, s]`` as ``R: a : s : * : * r`` (an all-zero ``R`` as the one
line ``R: * : * : * : * 0``: pomdpsol aborts on a file without ``R:``), with
``repr`` precision, so reading the file back gives the same numbers.  Names
that are not legal identifiers (factored labels) or that are reserved words of
the format (:data:`~engine.formats._common.CASSANDRA_RESERVED`: ``start``,
``uniform``, ``T``, ...) are rewritten (``start`` becomes ``start_``), and a
``#kbsdm {...}`` comment line keeps the labels and what else the format cannot
say (see :mod:`engine.formats._common`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from engine.errors import (
    ModelError,
    SourceSpan,
    UnknownModelName,
    UnknownName,
    did_you_mean,
)
from engine.files import write_atomic_text
from engine.formats._common import (
    CASSANDRA_RESERVED,
    READ_TOL,
    check_count,
    dump_header,
    find_header,
    header_observable,
    header_terminal,
    is_legal,
    is_number,
    legal_names,
    normalize_rows,
    num,
    row_sums,
    space_from_json,
    space_to_json,
)
from engine.model import ATOL, POMDP
from engine.spaces import Space

__all__ = ["parse_pomdp", "read_pomdp", "write_pomdp"]

_KEYWORD = re.compile(
    r"\s*(discount|values|states|actions|observations|start|T|O|R|E)\s*(include|exclude)?\s*:(.*)\Z"
)

_WILD = -1

#: A count of states, actions or observations: digits only (not `1e3`, `2.0`, `0x2`, `-3`)
_DIGITS = re.compile(r"[0-9]+\Z")


class _Names:
    """Name / index / ``*`` resolution for one of the three sets."""

    def __init__(self, kind: str, labels: list[str]) -> None:
        self.kind = kind
        self.labels = labels
        self.ids: dict[str, int] = {str(i): i for i in range(len(labels))}
        self.ids.update({name: i for i, name in enumerate(labels)})
        self.ids["*"] = _WILD

    def __len__(self) -> int:
        return len(self.labels)

    def get(self, token: str, span: SourceSpan) -> int:
        try:
            return self.ids[token]
        except KeyError:
            pass
        hint = did_you_mean(token, self.labels)
        if hint is None and len(self.labels) <= 12:
            hint = f"{self.kind}s: {', '.join(self.labels)}"
        raise UnknownModelName(f"unknown {self.kind} `{token}`", span=span, hint=hint)


class _Parser:
    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.text = text
        self.discount: float | None = None
        self.cost = False
        self.sets: dict[str, _Names] = {}
        self.start: np.ndarray | None = None
        self.start_line = 0
        self.terminal: list[int] = []
        self.header: dict[str, Any] | None = None
        self.header_line = 0
        # statement sequence number -> line
        self.lines: list[int] = []
        # T / O: parallel lists per kind
        self.ent: dict[str, list[list[Any]]] = {k: [[], [], [], [], []] for k in "TO"}
        self.rows: dict[str, list[tuple[int, int, int, Any]]] = {"T": [], "O": []}
        self.mats: dict[str, list[tuple[int, int, Any]]] = {"T": [], "O": []}
        self.rewards: list[tuple[int, int, int, int, int, float]] = []
        self.last_line = 1
        #: the line of each `states:` / `actions:` / `observations:` declaration
        self.set_lines: dict[str, int] = {}

    # -- helpers --------------------------------------------------------------
    def span(self, line: int) -> SourceSpan:
        return SourceSpan(self.path, line)

    def need(self, key: str, line: int) -> _Names:
        if key not in self.sets:
            raise ModelError(f"missing `{key}:` before this statement", span=self.span(line))
        return self.sets[key]

    def numbers(self, tokens: Sequence[str], line: int, what: str) -> np.ndarray:
        """``tokens`` as floats; every number of the format is finite (no nan, inf, 1e400)."""
        try:
            vals = np.array([float(t) for t in tokens], dtype=np.float64)
        except ValueError:
            bad = next(t for t in tokens if not is_number(t))
            raise ModelError(f"expected a number in {what}, found `{bad}`", span=self.span(line)) from None
        if not np.all(np.isfinite(vals)):
            bad = tokens[int(np.nonzero(~np.isfinite(vals))[0][0])]
            raise ModelError(f"expected a finite number in {what}, found `{bad}`",
                             span=self.span(line))
        return vals

    def probs(self, tokens: Sequence[str], line: int, n: int, what: str) -> np.ndarray:
        if len(tokens) != n:
            raise ModelError(
                f"{what} needs {n} probabilities, found {len(tokens)}", span=self.span(line)
            )
        vals = self.numbers(tokens, line, what)
        self.check_range(vals, line)
        return vals

    def check_range(self, vals: np.ndarray, line: int) -> None:
        if vals.size and (vals.min() < 0.0 or vals.max() > 1.0 + ATOL):
            bad = float(vals[(vals < 0.0) | (vals > 1.0 + ATOL)][0])
            raise ModelError(f"probability {bad!r} is outside [0, 1]", span=self.span(line))

    # -- driver -----------------------------------------------------------------
    def parse(self) -> None:
        kw: str | None = None
        mod = ""
        first: list[str] = []
        extra: list[str] = []
        kw_line = 0
        kw_text = ""  # the first line of the statement, after its keyword's colon
        for lineno, raw in enumerate(self.text.splitlines(), start=1):
            if "#" in raw:
                if raw.lstrip().startswith("#kbsdm ") and self.header is None:
                    self.header = find_header(raw.lstrip()[7:], self.span(lineno))
                    if self.header is not None:
                        self.header_line = lineno
                raw = raw.split("#", 1)[0]
            if not raw or raw.isspace():
                continue
            self.last_line = lineno
            if raw[0] in "TOR" and raw[1:2] == ":":  # fast path, most lines
                if kw is not None:
                    self.checked(kw, mod, first, extra, kw_line, kw_text)
                kw, mod, kw_line, kw_text = raw[0], "", lineno, raw[2:]
                first = kw_text.split(":")
                extra = []
                continue
            m = _KEYWORD.match(raw)
            if m is None:
                if kw is None:
                    raise ModelError(
                        "expected a statement (`discount:`, `states:`, `T:`, ...), "
                        f"found `{_shown(raw.split()[0])}`",
                        span=self.span(lineno),
                    )
                if kw in ("T", "O", "R") and _NUMERIC_LINE.match(raw) is None:
                    _check_continuation(kw, kw_line, raw, self.span(lineno))
                extra.extend(raw.split())
                continue
            if kw is not None:
                self.checked(kw, mod, first, extra, kw_line, kw_text)
            kw, mod, kw_line, kw_text = m.group(1), m.group(2) or "", lineno, m.group(3)
            first = kw_text.split(":")
            extra = []
        if kw is not None:
            self.checked(kw, mod, first, extra, kw_line, kw_text)

    def checked(self, kw: str, mod: str, parts: list[str], extra: list[str], line: int,
                text: str) -> None:
        """:meth:`statement`, whose error says so when its line holds a second statement.

        pomdp-solve and pomdpsol read ``T: a uniform T: b uniform`` as two
        statements; kbsdm reads one statement per line (a name may be a
        keyword of the format in kbsdm, so it does not split lines), and the
        error the joined statement gives (``unknown action `a uniform T```)
        is reworded to say why.
        """
        try:
            self.statement(kw, mod, parts, extra, line)
        except (ModelError, UnknownName) as exc:
            second = _second_statement(text)
            if second is None or exc.span is None or exc.span.line != line:
                raise
            raise ModelError(
                f"line {line} holds a second statement (`{second}:` after `{kw}:`): kbsdm reads "
                "one statement per line", span=exc.span,
                details=(f"read as one statement: {exc.message}",),
                hint=f"put the `{second}:` statement on a line of its own") from None

    def statement(self, kw: str, mod: str, parts: list[str], extra: list[str], line: int) -> None:
        if kw in ("T", "O", "R"):
            self.lines.append(line)
            seq = len(self.lines) - 1
            if kw == "R":
                self.reward(parts, extra, line, seq)
            else:
                self.probability(kw, parts, extra, line, seq)
            return
        if len(parts) != 1:
            raise ModelError(f"unexpected `:` in `{kw}:`", span=self.span(line))
        tokens = parts[0].split() + extra
        if kw == "discount":
            vals = self.numbers(tokens, line, "discount")
            if vals.size != 1:
                raise ModelError("`discount:` takes one number", span=self.span(line))
            if not 0.0 < vals[0] <= 1.0:
                raise ModelError(f"discount must lie in (0, 1], actual {float(vals[0])!r}",
                                 span=self.span(line))
            self.discount = float(vals[0])
        elif kw == "values":
            if tokens not in (["reward"], ["cost"]):
                raise ModelError("`values:` must be `reward` or `cost`", span=self.span(line))
            self.cost = tokens == ["cost"]
        elif kw in ("states", "actions", "observations"):
            if not tokens:
                raise ModelError(f"`{kw}:` needs a count or a list of names", span=self.span(line))
            if len(tokens) == 1 and _DIGITS.match(tokens[0]):
                check_count(int(tokens[0]), f"`{kw}:`", self.span(line))
                labels = [str(i) for i in range(int(tokens[0]))]
                if not labels:
                    raise ModelError(f"`{kw}:` must be at least 1", span=self.span(line))
            else:
                if len(tokens) == 1 and not is_legal(tokens[0]) and (
                        is_number(tokens[0]) or tokens[0][0] in "0123456789+-."):
                    # (`states: 1e3` was one state named `1e3`, and a later line was blamed)
                    raise ModelError(
                        f"`{kw}:` count `{_shown(tokens[0])}` is not a whole number written "
                        "in digits", span=self.span(line),
                        hint=f"write the count in digits (`{kw}: 3`) or list names that "
                        "start with a letter")
                for t in tokens:
                    if not is_legal(t):
                        raise ModelError(
                            f"`{kw}:` name `{_shown(t)}` is not a name of the format: a "
                            "letter, then letters, digits, `_` or `-`", span=self.span(line),
                            hint=f"a count stands alone (`{kw}: {_shown(t)}`)"
                            if _DIGITS.match(t) else None)
                labels = tokens
                dupes = sorted({t for t in labels if labels.count(t) > 1}) if len(set(labels)) != len(labels) else []
                if dupes:
                    raise ModelError(f"`{kw}:` lists `{dupes[0]}` twice", span=self.span(line))
            self.sets[kw] = _Names(kw[:-1], labels)
            self.set_lines[kw] = line
        elif kw == "start":
            self.start_line = line
            self.start = self.start_vector(mod, tokens, line)
        elif kw == "E":
            states = self.need("states", line)
            for t in tokens:
                s = states.get(t, self.span(line))
                self.terminal.extend(range(len(states)) if s == _WILD else [s])

    def start_vector(self, mod: str, tokens: list[str], line: int) -> np.ndarray:
        states = self.need("states", line)
        n = len(states)
        if not tokens:
            raise ModelError("`start:` needs a distribution or state names", span=self.span(line))
        if not mod:
            if tokens == ["uniform"]:
                return np.full(n, 1.0 / n)
            if all(is_number(t) for t in tokens):
                if len(tokens) == n:
                    return self.probs(tokens, line, n, "`start:`")
                raise ModelError(
                    f"`start:` lists {len(tokens)} number(s) for {n} states",
                    span=self.span(line),
                    hint=f"write {n} probabilities, or list states with `start include: {' '.join(tokens)}`",
                )
        chosen = np.zeros(n, dtype=bool)
        for t in tokens:
            s = states.get(t, self.span(line))
            if s == _WILD:
                chosen[:] = True
            else:
                chosen[s] = True
        if mod == "exclude":
            chosen = ~chosen
            if not chosen.any():
                raise ModelError("`start exclude:` excludes every state", span=self.span(line))
        return chosen / chosen.sum()

    # -- T and O ------------------------------------------------------------------
    def probability(self, kw: str, parts: list[str], extra: list[str], line: int, seq: int) -> None:
        actions = self.need("actions", line)
        states = self.need("states", line)
        cols = states if kw == "T" else self.need("observations", line)
        rowset = states
        if len(parts) == 3 and not extra:  # fast path for `T: a : s : s' p`
            last = parts[2].split()
            if len(last) == 2:
                a = actions.ids.get(parts[0].strip())
                s = rowset.ids.get(parts[1].strip())
                c = cols.ids.get(last[0])
                try:
                    p = float(last[1])
                except ValueError:
                    p = -1.0
                if a is not None and s is not None and c is not None and 0.0 <= p <= 1.0 + ATOL:
                    e = self.ent[kw]
                    e[0].append(seq)
                    e[1].append(a)
                    e[2].append(s)
                    e[3].append(c)
                    e[4].append(p)
                    return
        what = "transition" if kw == "T" else "observation"
        span = self.span(line)
        last = parts[-1].split() + extra
        head = [p.strip() for p in parts[:-1]]
        if len(parts) > 3:
            raise ModelError(f"too many `:` in a `{kw}:` statement", span=span)
        if not last:
            raise ModelError(f"`{kw}:` statement is incomplete", span=span)
        ids = [*head, last[0]]
        data = last[1:]
        if any(not i for i in ids):
            raise ModelError(f"`{kw}:` statement has an empty field", span=span)
        a = actions.get(ids[0], span)
        if len(ids) == 3:  # entry
            s = rowset.get(ids[1], span)
            c = cols.get(ids[2], span)
            if len(data) != 1:
                raise ModelError(f"`{kw}: a : x : y` takes one probability, found {len(data)}", span=span)
            p = self.numbers(data, line, what)
            self.check_range(p, line)
            e = self.ent[kw]
            e[0].append(seq)
            e[1].append(a)
            e[2].append(s)
            e[3].append(c)
            e[4].append(float(p[0]))
        elif len(ids) == 2:  # row
            s = rowset.get(ids[1], span)
            if data == ["uniform"]:
                row: Any = "uniform"
            elif data == ["reset"] and kw == "T":
                row = "reset"
            else:
                row = self.probs(data, line, len(cols), f"a `{kw}:` row")
            self.rows[kw].append((seq, a, s, row))
        else:  # matrix
            if data in (["uniform"], ["identity"]):
                if data == ["identity"] and len(cols) != len(rowset):
                    raise ModelError("`identity` needs as many observations as states", span=span)
                mat: Any = data[0]
            else:
                n = len(rowset) * len(cols)
                mat = self.probs(data, line, n, f"a `{kw}:` matrix").reshape(len(rowset), len(cols))
            self.mats[kw].append((seq, a, mat))

    # -- R --------------------------------------------------------------------------
    def reward(self, parts: list[str], extra: list[str], line: int, seq: int) -> None:
        actions = self.need("actions", line)
        states = self.need("states", line)
        obs = self.need("observations", line)
        span = self.span(line)
        if len(parts) > 4:
            raise ModelError("too many `:` in an `R:` statement", span=span)
        if len(parts) < 2:
            raise ModelError("`R:` needs at least `R: action : state`", span=span)
        last = parts[-1].split() + extra
        if not last:
            raise ModelError("`R:` statement is incomplete", span=span)
        ids = [p.strip() for p in parts[:-1]] + [last[0]]
        data = last[1:]
        a = actions.get(ids[0], span)
        s = states.get(ids[1], span)
        if len(ids) == 4:
            sp_ = states.get(ids[2], span)
            o = obs.get(ids[3], span)
            if len(data) != 1:
                raise ModelError(f"`R: a : s : s' : o` takes one value, found {len(data)}", span=span)
            self.rewards.append((seq, a, s, sp_, o, float(self.numbers(data, line, "a reward")[0])))
        elif len(ids) == 3:
            sp_ = states.get(ids[2], span)
            if len(data) != len(obs):
                raise ModelError(f"an `R: a : s : s'` row needs {len(obs)} values, found {len(data)}", span=span)
            vals = self.numbers(data, line, "a reward row")
            self.rewards.extend((seq, a, s, sp_, o, float(v)) for o, v in enumerate(vals))
        else:
            n = len(states) * len(obs)
            if len(data) != n:
                raise ModelError(f"an `R: a : s` matrix needs {n} values, found {len(data)}", span=span)
            vals = self.numbers(data, line, "a reward matrix").reshape(len(states), len(obs))
            self.rewards.extend(
                (seq, a, s, i, o, float(vals[i, o])) for i in range(len(states)) for o in range(len(obs))
            )

    # -- assembly ---------------------------------------------------------------------
    def matrices(self, kw: str) -> list[sp.csr_array]:
        states = self.sets["states"]
        ncols = len(states) if kw == "T" else len(self.sets["observations"])
        nrows = len(states)
        e = self.ent[kw]
        seq = np.array(e[0], dtype=np.int64)
        ea = np.array(e[1], dtype=np.int64)
        es = np.array(e[2], dtype=np.int64)
        ec = np.array(e[3], dtype=np.int64)
        ev = np.array(e[4], dtype=np.float64)
        out = []
        for a in range(len(self.sets["actions"])):
            out.append(self.one_matrix(kw, a, nrows, ncols, seq, ea, es, ec, ev))
        return out

    def one_matrix(self, kw: str, a: int, nrows: int, ncols: int, seq: np.ndarray, ea: np.ndarray,
                   es: np.ndarray, ec: np.ndarray, ev: np.ndarray) -> sp.csr_array:
        # The last statement that covers every cell of the matrix is the background.
        bg_seq, bg = -1, None
        for k, act, mat in self.mats[kw]:
            if act in (a, _WILD) and k > bg_seq:
                bg_seq, bg = k, mat
        for k, act, s, row in self.rows[kw]:
            if act in (a, _WILD) and s == _WILD and k > bg_seq:
                bg_seq, bg = k, ("row", row)
        sel = (ea == a) | (ea == _WILD)
        full = sel & (es == _WILD) & (ec == _WILD)
        if full.any():
            i = int(np.nonzero(full)[0][-1])
            if seq[i] > bg_seq:
                bg_seq, bg = int(seq[i]), ("const", float(ev[i]))
        sel &= seq > bg_seq
        sel &= ~((es == _WILD) & (ec == _WILD))
        s_, c_, v_, k_ = es[sel], ec[sel], ev[sel], seq[sel]
        # expand wildcards of the remaining entries
        parts_s, parts_c, parts_v, parts_k = [], [], [], []
        plain = (s_ != _WILD) & (c_ != _WILD)
        parts_s.append(s_[plain]); parts_c.append(c_[plain]); parts_v.append(v_[plain]); parts_k.append(k_[plain])
        ws = (s_ == _WILD) & (c_ != _WILD)
        if ws.any():
            parts_s.append(np.tile(np.arange(nrows), ws.sum()))
            parts_c.append(np.repeat(c_[ws], nrows))
            parts_v.append(np.repeat(v_[ws], nrows))
            parts_k.append(np.repeat(k_[ws], nrows))
        wc = (s_ != _WILD) & (c_ == _WILD)
        if wc.any():
            parts_s.append(np.repeat(s_[wc], ncols))
            parts_c.append(np.tile(np.arange(ncols), wc.sum()))
            parts_v.append(np.repeat(v_[wc], ncols))
            parts_k.append(np.repeat(k_[wc], ncols))
        for k, act, s, row in self.rows[kw]:
            if act in (a, _WILD) and s != _WILD and k > bg_seq:
                parts_s.append(np.full(ncols, s))
                parts_c.append(np.arange(ncols))
                parts_v.append(self.row_values(row, ncols))
                parts_k.append(np.full(ncols, k))
        rs = np.concatenate(parts_s)
        rc = np.concatenate(parts_c)
        rv = np.concatenate(parts_v)
        rk = np.concatenate(parts_k)
        if rs.size:
            order = np.lexsort((rk, rc, rs))
            rs, rc, rv = rs[order], rc[order], rv[order]
            last = np.ones(rs.size, dtype=bool)
            last[:-1] = (rs[1:] != rs[:-1]) | (rc[1:] != rc[:-1])
            rs, rc, rv = rs[last], rc[last], rv[last]
        over = sp.csr_array((rv, (rs, rc)), shape=(nrows, ncols))
        background = self.background(bg, nrows, ncols)
        if background is None:
            result = over
        else:
            mask = sp.csr_array((np.ones(rs.size), (rs, rc)), shape=(nrows, ncols))
            if sp.issparse(background):
                result = background - background.multiply(mask) + over
            else:
                dense = np.array(background)
                dense[rs, rc] = rv
                result = sp.csr_array(dense)
        result = sp.csr_array(result)
        result.eliminate_zeros()
        result.sort_indices()
        return result

    def row_values(self, row: Any, ncols: int) -> np.ndarray:
        if isinstance(row, str):
            if row == "uniform":
                return np.full(ncols, 1.0 / ncols)
            return self.initial()  # reset
        return np.asarray(row)

    def background(self, bg: Any, nrows: int, ncols: int) -> Any:
        if bg is None:
            return None
        if isinstance(bg, tuple):
            kind, val = bg
            if kind == "const":
                return None if val == 0.0 else np.full((nrows, ncols), val)
            return np.tile(self.row_values(val, ncols), (nrows, 1))
        if isinstance(bg, str):
            if bg == "identity":
                return sp.identity(nrows, format="csr")
            return np.full((nrows, ncols), 1.0 / ncols)
        return bg

    def initial(self) -> np.ndarray:
        n = len(self.sets["states"])
        return self.start if self.start is not None else np.full(n, 1.0 / n)

    def expected_reward(self, T: list[Any], Z: list[Any]) -> np.ndarray:
        A, S = len(self.sets["actions"]), len(self.sets["states"])
        R = np.zeros((A, S))
        base_seq = np.full((A, S), -1, dtype=np.int64)
        specific: list[tuple[int, int, int, int, int, float]] = []
        for e in self.rewards:
            k, a, s, sp_, o, v = e
            if sp_ == _WILD and o == _WILD:
                ai = slice(None) if a == _WILD else a
                si = slice(None) if s == _WILD else s
                R[ai, si] = v
                base_seq[ai, si] = k
            else:
                specific.append(e)
        if not specific:
            return R
        pairs: dict[tuple[int, int], list[tuple[int, int, float]]] = {}
        for k, a, s, sp_, o, v in specific:
            acts = range(A) if a == _WILD else (a,)
            sts = range(S) if s == _WILD else (s,)
            for ai in acts:
                for si in sts:
                    if base_seq[ai, si] < k:
                        pairs.setdefault((ai, si), []).append((sp_, o, v))
        for (a, s), items in pairs.items():
            row = sp.csr_array(T[a][[s], :])
            cols, probs = row.indices, row.data
            if cols.size == 0:
                continue
            z = Z[a][cols, :]
            z = np.asarray(z.toarray() if sp.issparse(z) else z)
            grid = np.full(z.shape, R[a, s])
            where = {int(c): i for i, c in enumerate(cols)}
            for sp_, o, v in items:
                if sp_ == _WILD:
                    r_sel: Any = slice(None)
                elif sp_ in where:
                    r_sel = where[sp_]
                else:
                    continue
                grid[r_sel, slice(None) if o == _WILD else o] = v
            R[a, s] = float(probs @ (z * grid).sum(axis=1))
        return R

    def last_statement(self, kw: str, a: int, s: int) -> int:
        """Line of the last statement that wrote to row ``s`` of ``kw`` for action ``a``."""
        best = -1
        e = self.ent[kw]
        for k, act, row in zip(e[0], e[1], e[2], strict=True):
            if act in (a, _WILD) and row in (s, _WILD):
                best = max(best, k)
        for k, act, row, _ in self.rows[kw]:
            if act in (a, _WILD) and row in (s, _WILD):
                best = max(best, k)
        for k, act, _ in self.mats[kw]:
            if act in (a, _WILD):
                best = max(best, k)
        return self.lines[best] if best >= 0 else 0

    def check_rows(self, kw: str, mats: list[Any]) -> list[Any]:
        what = "transition" if kw == "T" else "observation"
        out = []
        for a, m in enumerate(mats):
            sums = row_sums(m)
            bad = np.nonzero(np.abs(sums - 1.0) > READ_TOL)[0]
            if bad.size:
                s = int(bad[0])
                line = self.last_statement(kw, a, s)
                act = self.sets["actions"].labels[a]
                st = self.sets["states"].labels[s]
                where = "state" if kw == "T" else "next state"
                if sums[s] == 0.0:
                    msg = f"no {what} probabilities for action `{act}`, {where} `{st}`"
                    # (no statement gives any: the action's declaration, not the file's last line)
                    span = self.span(line or self.set_lines.get("actions", self.last_line))
                else:
                    msg = f"{what} probabilities do not sum to 1"
                    span = self.span(line)
                raise ModelError(
                    msg,
                    span=span,
                    details=(
                        f"action `{act}`, {where} `{st}`: sum = {sums[s]:.12g}"
                        + (f" ({bad.size} rows in all)" if bad.size > 1 else ""),
                    ),
                    hint=f"each `{kw}:` row must sum to 1 (within {READ_TOL:g})",
                )
            out.append(normalize_rows(m, sums))
        return out

    def model(self, name: str) -> POMDP:
        for key in ("states", "actions", "observations"):
            if key not in self.sets:
                raise ModelError(f"missing `{key}:` section", span=self.span(1))
        if self.discount is None:
            raise ModelError("missing `discount:` section", span=self.span(1))
        T = self.check_rows("T", self.matrices("T"))
        Z = self.check_rows("O", self.matrices("O"))
        b0 = self.initial()
        total = b0.sum()
        if abs(total - 1.0) > READ_TOL:
            raise ModelError(
                "the start distribution does not sum to 1",
                span=self.span(self.start_line or 1),
                details=(f"sum = {total:.12g}",),
            )
        if abs(total - 1.0) > ATOL:
            b0 = b0 / total
        R = self.expected_reward(T, Z)
        if self.cost:
            R = -R
        S = len(self.sets["states"])
        header = self.header or {}
        hspan = self.span(self.header_line) if self.header_line else None
        terminal = header_terminal(header, S, hspan)
        if self.terminal:
            terminal[np.asarray(self.terminal, dtype=np.int64)] = True
            keep = sp.diags_array((~terminal).astype(float))
            loop = sp.diags_array(terminal.astype(float))
            T = [sp.csr_array(keep @ t + loop) for t in T]
            R[:, terminal] = 0.0
        spaces = {}
        for key, default in (("states", "state"), ("actions", "action"), ("observations", "observation")):
            names = self.sets[key]
            if key in header:
                space = space_from_json(header[key], hspan)
                if len(space) != len(names):
                    raise ModelError(
                        f"kbsdm header: {key} has {len(space)} elements, the file {len(names)}", span=hspan
                    )
            else:
                space = Space.flat(default, names.labels)
            spaces[key] = space
        try:
            return POMDP(
                states=spaces["states"], actions=spaces["actions"], observations=spaces["observations"],
                T=tuple(T), Z=tuple(Z), R=R, discount=self.discount, initial=b0, terminal=terminal,
                observable=header_observable(header, spaces["states"], hspan),
                name=str(header.get("name", name)),
            )
        except ModelError as exc:
            if exc.span is None:
                span = self.span(1)
                hint = exc.hint
                if hspan is not None and _from_header(exc, header):
                    span = hspan  # (a bad `terminal` of the header was blamed on line 1)
                    # (the file's tensors are complete without the header: an edit of
                    # them that the header no longer matches is mended by dropping it)
                    hint = hint or ("the `#kbsdm` header no longer matches the file's "
                                    "tensors (edited by hand?): delete the header line, or "
                                    "its `terminal` / `observable` entry")
                raise ModelError(exc.message, span=span, details=exc.details,
                                 notes=exc.notes, hint=hint) from None
            raise


def _from_header(exc: ModelError, header: dict[str, Any]) -> bool:
    """Whether a model check that failed is about what only the ``#kbsdm`` header
    says: its terminal states (``E:`` states are made absorbing with zero reward
    when read, so they cannot fail) or its observable factors."""
    if "terminal" in header and exc.message.startswith("terminal state"):
        return True
    return "observable" in header and "observable factor" in exc.message


#: A statement's keyword and colon (`T:`, `start include:`, ...) inside a line
_KEYWORD_IN_LINE = re.compile(
    r"(?<!\S)(discount|values|states|actions|observations|start|T|O|R|E)\s*(?:include|exclude)?\s*:")


def _second_statement(text: str) -> str | None:
    """The keyword of a second statement in ``text`` (a line after its first
    keyword's colon), or None.  A keyword right after a `:` is a name in
    kbsdm (``T: a : T : b 1`` with a state named `T`), not a statement."""
    for m in _KEYWORD_IN_LINE.finditer(text):
        before = text[:m.start()].rstrip()
        if before and not before.endswith(":"):
            return m.group(1)
    return None


def _shown(token: str, limit: int = 40) -> str:
    """``token`` as an error message may print it: control and non-ASCII characters
    escaped (a binary file must not write to the terminal), at most ``limit`` characters."""
    text = token.encode("ascii", "backslashreplace").decode("ascii")
    text = "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in text)
    return text if len(text) <= limit else text[:limit] + "..."


#: A line of numbers only (the usual continuation of a `T:` / `O:` / `R:` matrix)
_NUMERIC_LINE = re.compile(
    r"\s*(?:[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?:\s+|\Z))*\Z")
#: The words a `T:` / `O:` matrix may be given by
_MATRIX_WORDS = frozenset(("uniform", "identity", "reset"))


def _check_continuation(kw: str, kw_line: int, raw: str, span: SourceSpan) -> None:
    """Refuse a line continuing a ``kw`` statement that holds something but numbers.

    (Otherwise its tokens join the statement of line ``kw_line``, which is then
    blamed: a mistyped keyword such as ``Rx:`` read as nine extra rewards.)
    """
    for token in raw.split():
        if token in _MATRIX_WORDS or (is_number(token) and math.isfinite(float(token))):
            continue
        if is_number(token):  # (nan, inf, 1e400)
            raise ModelError(f"expected a finite number continuing the `{kw}:` statement of "
                             f"line {kw_line}, found `{_shown(token)}`", span=span)
        looks = ":" in token or token[:1].isalpha()
        raise ModelError(
            f"expected numbers continuing the `{kw}:` statement of line {kw_line}, "
            f"found `{_shown(token)}`",
            span=span,
            hint="a statement starts with a keyword and a colon (`T:`, `O:`, `R:`, "
            "`discount:`, ...)" if looks else None,
        )


# -- public API ----------------------------------------------------------------------


def parse_pomdp(text: str, path: str = "<string>") -> POMDP:
    """Read a POMDP from the text of a Cassandra ``.pomdp`` file.

    Parameters
    ----------
    text
        The file's contents.
    path
        Used in error locations and as the model's default name.

    Raises
    ------
    ModelError
        With ``path:line`` of the offending statement.
    """
    parser = _Parser(text, path)
    parser.parse()
    return parser.model(Path(path).stem if path != "<string>" else "pomdp")


def read_pomdp(path: str | Path) -> POMDP:
    """Read a Cassandra ``.pomdp`` file (see the module docstring for the forms).

    A UTF-8 byte-order mark is skipped, as the ``.pomdpx`` reader's XML
    parser skips it (it was reported as a statement ``\ufeff``).
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8-sig", errors="replace")
    return parse_pomdp(text, str(path))


def _names(space: Space, prefix: str) -> tuple[list[str], bool]:
    """Names to write for a space, and whether the count form ``states: N`` fits."""
    labels = list(space.labels)
    if labels == [str(i) for i in range(len(labels))]:
        return labels, True
    return legal_names(labels, prefix, CASSANDRA_RESERVED), False


def _needs_header(space: Space, names: list[str], default: str) -> bool:
    return space != Space.flat(default, names)


def write_pomdp(model: POMDP, path: str | Path, *, terminal_lines: bool = False) -> None:
    """Write ``model`` as a Cassandra ``.pomdp`` file that reads back exactly.

    Parameters
    ----------
    model
        Any valid POMDP; labels that are not identifiers are rewritten.
    path
        Destination (written in one go).
    terminal_lines
        Also write zmdp's ``E:`` line for terminal states.  Off by default:
        pomdp-solve and SARSOP reject it, and terminal states are absorbing
        with zero reward anyway; the ``#kbsdm`` header keeps them.
    """
    write_atomic_text(path, format_pomdp(model, terminal_lines=terminal_lines))


def format_pomdp(model: POMDP, *, terminal_lines: bool = False) -> str:
    """The text :func:`write_pomdp` writes."""
    header: dict[str, Any] = {"name": model.name}
    sections = []
    ids = {}
    for key, space, default, prefix in (
        ("states", model.states, "state", "s"),
        ("actions", model.actions, "action", "a"),
        ("observations", model.observations, "observation", "o"),
    ):
        names, count = _names(space, prefix)
        if _needs_header(space, names, default):
            header[key] = space_to_json(space)
        sections.append(f"{key}: {len(names)}" if count else f"{key}: {' '.join(names)}")
        ids[key] = names
    if model.observable:
        header["observable"] = list(model.observable)
    term = [int(i) for i in np.nonzero(model.terminal)[0]]
    if term:
        header["terminal"] = term
    out = [f"# {model.name}: written by kbsdm (Cassandra POMDP format)",
           "#kbsdm " + dump_header(header),
           f"discount: {num(model.discount)}", "values: reward", *sections]
    out.append("start: " + " ".join(num(x) for x in model.initial.tolist()))
    if terminal_lines and term:
        out.append("E: " + " ".join(ids["states"][i] for i in term))
    st, ac, ob = ids["states"], ids["actions"], ids["observations"]
    for kw, mats, cols in (("T", model.T, st), ("O", model.Z, ob)):
        for a, m in enumerate(mats):
            coo = sp.coo_array(m) if sp.issparse(m) else sp.coo_array(np.asarray(m))
            order = np.lexsort((coo.col, coo.row))
            an = ac[a]
            out.extend(
                f"{kw}: {an} : {st[r]} : {cols[c]} {num(v)}"
                for r, c, v in zip(coo.row[order].tolist(), coo.col[order].tolist(),
                                   coo.data[order].tolist(), strict=True)
            )
    n_rewards = len(out)
    for a in range(model.n_actions):
        row = model.R[a]
        for s in np.nonzero(row)[0].tolist():
            out.append(f"R: {ac[a]} : {st[s]} : * : * {num(row[s])}")
    if len(out) == n_rewards:
        # (no `R:` line at all makes pomdpsol abort: decision-tree.c dtGetInternal)
        out.append("R: * : * : * : * 0")
    out.append("")
    return "\n".join(out)
