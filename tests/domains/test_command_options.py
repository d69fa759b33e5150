"""The shared experiment options (domains/commands/options.py)."""

from __future__ import annotations

import argparse

import pytest

from domains.commands.options import add_jobs_option, add_run_options, cluster_address, positive_int


def test_positive_int_accepts_whole_numbers_from_one():
    assert positive_int("1") == 1 and positive_int("3000") == 3000


@pytest.mark.parametrize("text, message", [("0", "at least 1"), ("-5", "at least 1"), ("2.5", "whole number"),
                                           ("many", "whole number")])
def test_positive_int_refuses_with_the_reason(text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=message):
        positive_int(text)


def test_jobs_option_takes_counts_and_auto():
    from planners.solvers.parallel import available_cores, resolve_jobs

    p = argparse.ArgumentParser()
    add_jobs_option(p)
    assert p.parse_args([]).jobs == 1
    assert p.parse_args(["--jobs", "3"]).jobs == 3 and p.parse_args(["-j", "2"]).jobs == 2
    # `auto` stays a word: resolve_jobs makes it this machine's cores, or the
    # cluster's CPUs with --cluster
    assert p.parse_args(["--jobs", "auto"]).jobs == "auto"
    assert resolve_jobs(p.parse_args(["--jobs", "auto"]).jobs) == available_cores()
    for bad in ("0", "-2", "two"):
        with pytest.raises(SystemExit):
            p.parse_args(["--jobs", bad])


def test_cluster_option_takes_the_forms_ray_joins():
    p = argparse.ArgumentParser()
    add_jobs_option(p)
    assert p.parse_args([]).cluster is None
    for form in ("local", "auto", "10.0.0.5:6379", "head.lab:6379", "ray://head.lab:10001"):
        assert p.parse_args(["--cluster", form]).cluster == form
    for bad in ("nowhere", "head.lab", ":6379", "head:port"):
        with pytest.raises(argparse.ArgumentTypeError, match="must be `local`, `auto`"):
            cluster_address(bad)


def test_run_options_defaults_and_optional_parts():
    p = argparse.ArgumentParser()
    add_run_options(p, trials=7, trials_help="trials", timeout=2.5)
    args = p.parse_args([])
    assert (args.trials, args.seed, args.timeout, args.json, args.plot) == (7, 0, 2.5, False, None)
    bare = argparse.ArgumentParser()
    add_run_options(bare, trials=1, trials_help="trials", plot=False)
    names = vars(bare.parse_args([]))
    assert "timeout" not in names and "plot" not in names


@pytest.mark.parametrize(
    "argv, message",
    [
        (["dialog", "--seed", "-1"], "argument --seed: must be a whole number of at least 0"),
        (["dialog", "--depth", "0"], "argument --depth: must be at least 1"),
        (["dialog", "--max-turns", "0"], "argument --max-turns: must be at least 1"),
        (["dialog", "--timeout", "0"], "argument --timeout: must be greater than 0"),
        (["dialog", "--timeout", "-3"], "argument --timeout: must be greater than 0"),
        (["objects", "query", "blue", "--timeout", "-1"], "argument --timeout: must be"),
        (["objects", "learn", "--write-kb", ".", "--seed", "-1"], "argument --seed: must be"),
        (["learn-intention", "--seed", "-1"], "argument --seed: must be a whole number"),
        (["learn-intention", "--threads", "0"], "argument --threads: must be at least 1"),
        (["learn-intention", "--hidden", "0"], "argument --hidden: must be at least 1"),
        (["learn-intention", "--window", "500"], "--window 500 is longer than the resampled tracks"),
        (["experiment", "all", "--scale", "0"], "argument --scale: must be greater than 0"),
        (["experiment", "all", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "corpp", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "dialog", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "objects", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "search", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "intention", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "corpp", "--timeout", "nan"], "argument --timeout: expected a finite"),
        (["experiment", "dialog", "--kb-sizes", "0"], "argument --kb-sizes: KB size 0 is not"),
        (["experiment", "dialog", "--kb-sizes", "ten"], "argument --kb-sizes: must be comma"),
        (["experiment", "dialog", "--kb-sizes", "11"], "argument --kb-sizes: KB size 11 is not"),
        (["experiment", "dialog", "--share-unknown", "2"], "argument --share-unknown: must lie"),
        (["demo", "--sections", "bogus"], "argument --sections: unknown section `bogus`"),
        (["demo", "--sections", ""], "argument --sections: names no section"),
        (["demo", "--sections", "dialg"], "Did you mean `dialog`?"),
        (["demo", "--trials", "0"], "argument --trials: must be at least 1, got 0"),
        (["demo", "--episodes", "-1"], "argument --episodes: must be at least 1"),
        (["demo", "--scale", "-1"], "argument --scale: must be greater than 0"),
        (["demo", "--scale", "nan"], "argument --scale: expected a finite number"),
        (["demo", "--seed", "-1"], "argument --seed: must be"),
        (["experiment", "objects", "--jobs", "0"], "argument --jobs/-j: must be a positive integer or `auto`"),
        (["experiment", "search", "-j", "two"], "argument --jobs/-j: must be a positive integer"),
        (["experiment", "all", "--jobs", "-2"], "argument --jobs/-j: must be a positive integer"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, list) else None,
)
def test_bad_option_values_are_usage_errors(argv, message, capsys) -> None:
    """A bad value exits 2 under the (sub)task's own usage, before any work."""
    from engine.cli import main

    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    task = " ".join(a for a in argv[:2] if not a.startswith("-") and a not in ("blue", "."))
    assert f"kbsdm {task}: error: " in err


def test_documented_invocations_still_parse() -> None:
    """The README's and docs/experiments.md's option values stay valid."""
    from engine.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["demo", "--sections", "tiger,reasoning", "--scale", "0.1"])
    assert set(args.sections) == {"tiger", "reasoning"} and args.scale == 0.1
    args = parser.parse_args(["demo"])
    assert args.sections == ["reasoning", "corpp", "lcorpp", "dialog", "objects", "search", "tiger"]
    args = parser.parse_args(["experiment", "dialog", "--kb-sizes", "17,26,37", "--seed", "0"])
    assert args.kb_sizes == [17, 26, 37]
    assert parser.parse_args(["experiment", "dialog"]).kb_sizes == [17, 26, 37]
    args = parser.parse_args(["experiment", "all", "--scale", "0.05", "--dry-run"])
    assert args.scale == 0.05 and args.dry_run
