"""The shared experiment options (domains/commands/options.py)."""

from __future__ import annotations

import argparse

import pytest

from domains.commands.options import add_run_options, positive_int


def test_positive_int_accepts_whole_numbers_from_one():
    assert positive_int("1") == 1 and positive_int("3000") == 3000


@pytest.mark.parametrize("text, message", [("0", "at least 1"), ("-5", "at least 1"), ("2.5", "whole number"),
                                           ("many", "whole number")])
def test_positive_int_refuses_with_the_reason(text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        positive_int(text)


def test_run_options_defaults_and_optional_parts():
    p = argparse.ArgumentParser()
    add_run_options(p, trials=7, trials_help="trials", timeout=2.5)
    args = p.parse_args([])
    assert (args.trials, args.seed, args.timeout, args.json, args.plot) == (7, 0, 2.5, False, None)
    bare = argparse.ArgumentParser()
    add_run_options(bare, trials=1, trials_help="trials", plot=False)
    names = vars(bare.parse_args([]))
    assert "timeout" not in names and "plot" not in names
