"""ConfusionMatrix (planners/intention_learning.py): rows are the true intention, columns the output.

QA s17 finding 1: the hand example of tests/domains/intention/test_intention_learning.py
has equal off-diagonal cells, so a transposed matrix passed it; this one does not.
"""

from __future__ import annotations

from fractions import Fraction

from planners.intention_learning import ConfusionMatrix


def test_confusion_rows_are_the_true_intention_on_an_asymmetric_example() -> None:
    # true:      1 1 1 1 0 0 0
    # predicted: 1 1 0 0 1 0 0
    # counted by hand, 1 = interested / one:
    #   interested (the four true 1s):         said one 2, zero 2
    #   not_interested (the three true 0s):    said one 1, zero 2
    # so the rows (interested, not_interested) x columns (one, zero) are [[2, 2], [1, 2]];
    # the transpose [[2, 1], [2, 2]] differs.
    c = ConfusionMatrix.from_labels([1, 1, 1, 1, 0, 0, 0], [1, 1, 0, 0, 1, 0, 0])
    assert c.counts.tolist() == [[2, 2], [1, 2]]
    assert c.count("zero", "interested") == 2
    assert c.count("one", "not_interested") == 1
    assert c.rate("one", "interested") == Fraction(2, 4)
    assert c.rate("one", "not_interested") == Fraction(1, 3)
    assert c.rate("zero", "not_interested") == Fraction(2, 3)
