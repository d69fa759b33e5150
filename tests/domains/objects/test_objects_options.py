"""``kbsdm objects ...`` and ``kbsdm experiment objects``: options, usage errors before any work, help."""

from __future__ import annotations

import pytest

from engine.cli import main


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if the experiment starts (reading the data, learning, solving)."""
    import domains.objects.experiment as ex

    def work(*args: object, **kwargs: object) -> None:
        raise AssertionError("the experiment ran")

    for name in ("open_world", "run_objects", "run_super"):
        monkeypatch.setattr(ex, name, work)


def _usage_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


@pytest.mark.parametrize("command", [["experiment", "objects"], ["objects", "experiment"]])
def test_a_zero_gap_is_a_usage_error(command: list[str], capsys, no_work) -> None:
    # QA: --gap 0 was accepted and failed after ~18 s of perception learning
    err = _usage_error([*command, "--gap", "0", "--trials", "2"], capsys)
    assert "argument --gap: must be greater than 0, got 0" in err


def test_dataset_folder_is_found_from_the_shared_data_folder(tmp_path) -> None:
    from domains.objects.data import SINAPOV14, THOMASON16, dataset_folder

    shared = tmp_path / "data"
    for name in (SINAPOV14, THOMASON16):
        (shared / "mpi" / name).mkdir(parents=True)
    for name in (SINAPOV14, THOMASON16):
        own = shared / "mpi" / name
        assert dataset_folder(shared, name) == own  # the shared data folder (QA: refused)
        assert dataset_folder(shared / "mpi", name) == own  # the mpi folder, as before
        assert dataset_folder(own, name) == own  # the data set's own folder, as before
    assert dataset_folder(tmp_path / "other", SINAPOV14) == tmp_path / "other"


@pytest.mark.parametrize("sub", ["", "mpi"], ids=["shared", "mpi"])
def test_experiment_reads_the_shared_data_folder_and_its_mpi_folder(sinapov14_dir, sub, capsys) -> None:
    # QA: `--data ../shared/data` (what every other command takes) failed
    # "no such data file ../shared/data/objects.txt"
    data = sinapov14_dir.parents[1] / sub
    argv = ["experiment", "objects", "--data", str(data), "--perception", "shipped", "--trials", "1",
            "--properties", "2", "--timeout", "0.2", "--json"]
    assert main(argv) == 0
    assert '"agent": "momdp"' in capsys.readouterr().out


DATA = "--data DIR  the shared data folder, or the mpi folder in it (default: ../shared/data beside the repository)"
DATASET = "the MPI data set: sinapov14 or thomason16 (default sinapov14)"


@pytest.mark.parametrize(
    "command, shown",
    [
        (["objects", "learn"], [DATA, DATASET]),
        (["objects", "experiment"], [DATA, DATASET]),
        (["experiment", "objects"], [DATA, DATASET]),
        (["objects", "query"], ["--timeout S  SARSOP time limit in seconds (default 5)",
                                "(default: the KB's own, thomason16 in kb/objects)"]),
    ],
    ids=["objects learn", "objects experiment", "experiment objects", "objects query"],
)
def test_help_shows_the_defaults_of_data_dataset_and_timeout(command, shown, capsys, monkeypatch) -> None:
    # QA: no default shown for --data, no help for --dataset and query's --timeout
    monkeypatch.setenv("COLUMNS", "400")  # one line per option
    with pytest.raises(SystemExit) as info:
        main([*command, "--help"])
    assert info.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    for text in shown:
        assert " ".join(text.split()) in out


@pytest.mark.parametrize("properties, most", [(None, 5), ("1", 6), ("3", 4)])
def test_too_many_irrelevant_predicates_are_refused_before_the_work(properties, most, capsys, no_work) -> None:
    # QA: --irrelevant 40 worked ~2 min, then failed with clingo's overflow and a hint
    # (`kbsdm objects learn ... --max-denominator 10`) the experiment cannot use
    extra = [] if properties is None else ["--properties", properties]
    queried = 2 if properties is None else int(properties)
    err = _usage_error(["experiment", "objects", "--trials", "2", "--irrelevant", "40", *extra], capsys)
    assert (f"--irrelevant 40: {queried} queried + 40 irrelevant predicates make "
            f"models of {queried + 40} predicates, more than the 7 whose rates") in err
    # (the error line: the usage lines above it list the experiment's own --max-denominator)
    line = next(t for t in err.splitlines() if "error:" in t)
    assert f"give --irrelevant {most} or fewer" in line and "max-denominator" not in line
    err = _usage_error(["experiment", "objects", "--irrelevant", str(most + 1), *extra], capsys)
    assert f"give --irrelevant {most} or fewer" in err
    with pytest.raises(AssertionError, match="the experiment ran"):  # the limit itself is accepted
        main(["experiment", "objects", "--irrelevant", str(most), *extra])


def test_run_super_refuses_too_many_predicates_before_learning(monkeypatch) -> None:
    import domains.objects.experiment as ex
    from engine.errors import EngineError

    def never(*args, **kwargs):
        raise AssertionError("learned before refusing")

    monkeypatch.setattr(ex, "open_world", never)
    with pytest.raises(EngineError, match="2 queried \\+ 6 irrelevant predicates make models of 8"):
        ex.run_super("sinapov14", "unused", trials=1, levels=range(7), properties=2)


@pytest.fixture
def figures(monkeypatch: pytest.MonkeyPatch) -> list[dict]:
    """The title and x ticks of every panel of each objects figure drawn."""
    from contextlib import contextmanager

    import domains.objects.plots as plots

    seen: list[dict] = []
    real = plots.figure

    @contextmanager
    def spy(*args, **kwargs):
        with real(*args, **kwargs) as (fig, axes):
            yield fig, axes
            seen.append({"title": kwargs.get("title"),
                         "xticks": [list(ax.get_xticks()) for ax in axes[0]]})

    monkeypatch.setattr(plots, "figure", spy)
    return seen


def _momdp(irrelevant: int, properties: int) -> dict:
    m = {"mean": 1.0, "ci_low": 0.5, "ci_high": 1.5, "n": 2}
    return {"experiment": "objects", "agent": "momdp", "seed": 0,
            "metrics": {"cost": m, "accuracy": m, "reward": m, "policy_seconds": m},
            "condition": {"dataset": "sinapov14", "properties": properties, "irrelevant": irrelevant}}


def test_super_figure_counts_irrelevant_predicates_in_whole_numbers(tmp_path, figures) -> None:
    # QA: the x axis of irrelevant predicates had ticks 0.0, 0.2, ..., 1.0
    from domains.objects.plots import super_figure

    super_figure(tmp_path / "s.png", [_momdp(n, 2) for n in (0, 1)])
    assert figures[0]["xticks"] == [[0, 1]] * 3


def test_super_plot_title_names_the_queried_properties(tmp_path, figures, monkeypatch, capsys) -> None:
    # QA: the title said "2 queried + n irrelevant predicates" whatever --properties said
    import domains.objects.experiment as ex

    monkeypatch.setattr(ex, "open_world", _no_world)
    monkeypatch.setattr(ex, "run_super", lambda *a, properties, levels, **k: [_momdp(n, properties) for n in levels])
    argv = ["experiment", "objects", "--properties", "3", "--irrelevant", "1", "--trials", "5",
            "--json", "--plot", str(tmp_path)]
    assert main(argv) == 0
    assert figures[0]["title"] == "sinapov14: 3 queried + n irrelevant predicates, 5 trials"
    assert figures[0]["xticks"] == [[0, 1]] * 3
    assert (tmp_path / "objects_sinapov14_super.png").is_file()


def test_irrelevant_help_does_not_say_two_queried(capsys, monkeypatch) -> None:
    monkeypatch.setenv("COLUMNS", "400")
    with pytest.raises(SystemExit):
        main(["experiment", "objects", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(2 queried)" not in out
    assert "0..N irrelevant predicates besides the queried ones (--properties, default 2)" in out


def _no_world(*args, **kwargs):
    from contextlib import nullcontext

    return nullcontext(None)
