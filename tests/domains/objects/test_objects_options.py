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
