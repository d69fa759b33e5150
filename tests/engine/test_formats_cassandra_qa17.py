"""Cassandra .pomdp reader: several wildcard entries of one action and one kind.

QA s17 finding 5: every fixture and benchmark had at most one wildcard line per
action and kind, where np.tile and np.repeat of the expansion agree.  The expected
tensors are written out by hand from the format's definition (Cassandra's pomdp-file
spec: ``T: a : * : s' p`` sets T(s'|s, a) = p for every start state s, and
``O: a : s' : * p`` sets O(o|s', a) = p for every observation o).
"""

from __future__ import annotations

import numpy as np

from engine.formats.cassandra import parse_pomdp

HEAD = "discount: 0.9\nstates: 3\nactions: a\nobservations: x y\n"


def test_several_start_state_wildcards_of_one_action() -> None:
    text = HEAD + ("T: a : * : 0 0.2\nT: a : * : 1 0.3\nT: a : * : 2 0.5\n"
                   "O: a uniform\n")
    m = parse_pomdp(text)
    # by hand: every row of T(.|s, a) is (0.2, 0.3, 0.5)
    np.testing.assert_array_equal(m.dense_T()[0], [[0.2, 0.3, 0.5]] * 3)
    np.testing.assert_array_equal(m.dense_Z()[0], [[0.5, 0.5]] * 3)


def test_several_observation_wildcards_of_one_action() -> None:
    text = HEAD + ("T: a identity\n"
                   "O: a : 0 : * 0.5\nO: a : 1 : * 0.5\nO: a : 2 : x 1\n")
    m = parse_pomdp(text)
    # by hand: O rows of end states 0 and 1 are (0.5, 0.5); end state 2 sees x surely
    np.testing.assert_array_equal(m.dense_Z()[0], [[0.5, 0.5], [0.5, 0.5], [1.0, 0.0]])
    np.testing.assert_array_equal(m.dense_T()[0], np.eye(3))
