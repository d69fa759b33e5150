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
def test_experiment_reads_the_shared_data_folder_and_its_mpi_folder(shared_dir, sub, capsys) -> None:
    # QA: `--data ../shared/data` (what every other command takes) failed
    # "no such data file ../shared/data/objects.txt"
    data = shared_dir / "data" / sub
    if not (shared_dir / "data" / "mpi" / "sinapov14_icra2014" / "confusion_matrices_train12.csv").is_file():
        pytest.skip("../shared/data/mpi lacks Sinapov14's confusion counts")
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
