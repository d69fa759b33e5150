"""`kbsdm demo`, the README's main job, runs on the shipped knowledge."""

from __future__ import annotations

import json

import pytest

from domains.intention.data import default_data_dir
from engine.cli import main


def _demo(tmp_path, capsys, *args: str) -> dict:
    status = main(["demo", "--json", "--out", str(tmp_path), *args])
    assert status == 0
    return json.loads(capsys.readouterr().out)


def test_demo_reasoning_corpp_tiger(tmp_path, capsys) -> None:
    report = _demo(tmp_path, capsys, "--sections", "reasoning,corpp,tiger", "--trials", "3", "--timeout", "2")
    # 3 times x 2 locations in kb/intention/context.plog
    assert len(report["prior"]) == 6
    # P(interested | afternoon, library, one) = 0.875397 by brute-force
    # enumeration of the same program (../shared/anchors-kb.md, section 3.2)
    row = next(r for r in report["prior"] if (r["time"], r["location"]) == ("afternoon", "library"))
    assert abs(row["p_classifier_one"] - 0.875397) < 1e-6
    assert [s["strategy"] for s in report["corpp"]["scores"]] == ["L", "R", "L+R", "P", "R+P", "L+R+P"]
    assert (tmp_path / "corpp.png").stat().st_size > 0
    # Tiger's optimum at discount 0.95 is 19.3713 (../shared/models/REFERENCE.md)
    assert report["tiger"]["lower"] <= 19.3713 + 1e-4
    assert report["tiger"]["upper"] >= 19.3713 - 1e-4
    assert "dialog" not in report  # only the sections asked for run


@pytest.mark.skipif(not default_data_dir().is_dir(), reason="needs ../shared/data")
def test_demo_planner_sections_report_every_agent(tmp_path, capsys) -> None:
    report = _demo(
        tmp_path, capsys, "--sections", "lcorpp,dialog,objects,search",
        "--scale", "0.05", "--epochs", "2", "--episodes", "40",
    )
    # each section reports every agent of its experiment, on the trials asked for
    # (--scale 0.05: LCORPP 100 -> 5, dialog 40 -> 2, objects 10 -> 1 (at least one))
    lcorpp = {r["agent"]: r for r in report["lcorpp"]}
    assert set(lcorpp) == {"L", "R", "P", "L+R", "R+P", "LCORPP"}
    assert all(r["metrics"]["f1"]["n"] == 5 for r in lcorpp.values())
    assert {r["agent"] for r in report["dialog"]} == {"dual_track", "baseline_1", "baseline_2", "fixed_n"}
    assert all(r["metrics"]["success"]["n"] == 2 for r in report["dialog"])
    assert {r["agent"] for r in report["objects"]} == {
        "momdp", "random", "random_plus", "predefined", "predefined_plus"
    }
    rooms = {r["condition"]["room"] for r in report["search"]}
    assert rooms == {"kitchen", "living_room", "bedroom", "bathroom", "all"}
    # the sweep looks at all five locations of kb/search/map.lp: a stay at kitchen (1 unit),
    # hall 1, bathroom 2, back to hall 2, living_room 1, bedroom 1 = 8 units x 10 per unit = 80
    sweep = [r for r in report["search"] if r["agent"] == "predefined"]
    assert all(r["metrics"]["cost"]["mean"] == pytest.approx(80.0) for r in sweep)


def test_demo_objects_says_synthetic_when_the_real_counts_are_missing(tmp_path, capsys) -> None:
    # a data folder whose mpi/ lacks Sinapov14's confusion counts falls back to the
    # synthetic set; the section used to call that run "as shipped with the data"
    (tmp_path / "data" / "mpi").mkdir(parents=True)
    status = main(["demo", "--sections", "objects", "--scale", "0.05",
                   "--data", str(tmp_path / "data"), "--out", str(tmp_path / "out")])
    assert status == 0
    out = capsys.readouterr().out
    assert "the synthetic data set, learned on the spot" in out
    assert "as shipped with the data" not in out


def test_demo_timeout_reaches_every_section(tmp_path, capsys, monkeypatch) -> None:
    # --timeout was read by the Tiger section only; every section's solves now take it.
    import domains.commands.demo as demo
    import domains.dialog.experiment
    import domains.intention.corpp
    import domains.intention.lcorpp
    import domains.objects.experiment
    import domains.search.experiment

    seen: dict[str, float] = {}

    def spy(name, key, result):
        def call(*args, **kwargs):
            seen[name] = kwargs[key]
            return result
        return call

    class Corpp:
        scores: list = []
        policies_solved = 0
        classifier: dict = {}

        def to_dict(self):
            return {}

        def records(self):
            return []

    class Tiger:
        lower = upper = elapsed = 0.0

    monkeypatch.setattr(domains.intention.corpp, "run_corpp", spy("corpp", "solver_timeout", Corpp()))
    monkeypatch.setattr(domains.intention.lcorpp, "demo_records", spy("lcorpp", "solver_timeout", []))
    monkeypatch.setattr(domains.dialog.experiment, "demo", spy("dialog", "timeout", []))
    monkeypatch.setattr(domains.objects.experiment, "demo_records", spy("objects", "timeout", []))
    monkeypatch.setattr(domains.search.experiment, "demo_records", spy("search", "timeout", []))
    monkeypatch.setattr("planners.solvers.solve", spy("tiger", "timeout", Tiger()))
    data = tmp_path / "data"
    (data / "lcorpp_trajectories").mkdir(parents=True)
    (data / "sarp_scene_graphs").mkdir()
    sections = "corpp,lcorpp,dialog,objects,search,tiger"
    _demo(tmp_path, capsys, "--sections", sections, "--data", str(data), "--timeout", "0.7")
    assert seen == dict.fromkeys(sections.split(","), 0.7)
    _demo(tmp_path, capsys, "--sections", sections, "--data", str(data))
    assert seen == demo.SECTION_TIMEOUTS


def test_demo_names_the_classifier_rules_of_its_reasoning_and_corpp_sections(tmp_path, capsys) -> None:
    # A learned.plog in kb/intention changed the demo's reasoning table and CORPP numbers
    # (L's F1 0.670 -> 0.810) while it said only "the confusion rates in the knowledge files".
    import shutil

    import numpy as np

    from domains.commands.demo import corpp_section
    from domains.intention.knowledge import write_learned
    from engine.knowledge import shipped_kb
    from planners.intention_learning import ConfusionMatrix

    assert main(["demo", "--sections", "reasoning,corpp", "--trials", "2", "--timeout", "5",
                 "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    reasoning, corpp = out.split("2. CORPP")
    assert "The classifier columns use the rates of" in reasoning
    assert "The classifier is simulated with the rates of" in corpp
    for part in (reasoning, corpp):
        assert "classifier.plog (hand-set):" in part
        assert "pr(classifier=one | intention=interested) = 76/100" in part
    kb = tmp_path / "intention"
    shutil.copytree(shipped_kb("intention"), kb)
    write_learned(kb, ConfusionMatrix(np.array([[63, 0], [7, 53]])))
    result = corpp_section(kb=str(kb), trials=2, seed=0, timeout=5.0, out=None, quiet=False)
    out = capsys.readouterr().out
    assert f"the rates of {kb / 'learned.plog'} (generated):" in out
    assert "pr(classifier=one | intention=not_interested) = 7/60" in out
    assert "delete it to go back to them" in out
    assert result["corpp"]["classifier"]["rules"] == [
        "pr(classifier=one | intention=interested) = 63/63",
        "pr(classifier=one | intention=not_interested) = 7/60",
    ]


def test_corpp_figure_has_the_records_intervals_and_y_labels(tmp_path, monkeypatch) -> None:
    # (before: F1 bars without error bars although the records carry bootstrap
    # intervals, and the panels named by titles, the y axes unlabelled; the
    # figure of `kbsdm demo` and of `kbsdm experiment corpp --plot`)
    import matplotlib.figure
    import numpy as np

    from domains.commands.demo import corpp_section

    drawn = []
    save = matplotlib.figure.Figure.savefig

    def keep(fig, *args, **kwargs):
        drawn.append(fig)
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    result = corpp_section(kb=None, trials=6, seed=0, timeout=2.0, out=tmp_path, quiet=True)
    assert result["corpp_plot"] == str(tmp_path / "corpp.png")
    assert (tmp_path / "corpp.png").read_bytes()[:4] == b"\x89PNG"
    (fig,) = drawn
    axes = {ax.get_ylabel(): ax for ax in fig.axes}
    assert set(axes) == {"F1 score", "interaction cost"}
    records = {r["agent"]: r["metrics"] for r in result["corpp_records"]}
    agents = [s["strategy"] for s in result["corpp"]["scores"]]
    for label, name in (("F1 score", "f1"), ("interaction cost", "cost")):
        ax = axes[label]
        assert [t.get_text() for t in ax.get_xticklabels()] == agents
        bars = [p.get_height() for p in ax.patches]
        assert bars == pytest.approx([records[a][name]["mean"] for a in agents])
        # one vertical error bar per strategy with a finite interval, from ci_low to ci_high
        segments = [seg for c in ax.collections for seg in c.get_segments()]
        want = [(records[a][name]["ci_low"], records[a][name]["ci_high"]) for a in agents
                if np.isfinite(records[a][name]["ci_low"])]
        got = sorted((float(s[0][1]), float(s[1][1])) for s in segments)
        assert want and np.allclose(got, sorted(want)), (name, got, want)
