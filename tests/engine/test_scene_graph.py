"""Scene-graph facts, the global union and the potentials reader."""

from __future__ import annotations

import pytest

from engine.errors import EngineError, KBSyntaxError, KnowledgeError
from engine.scene_graph import (
    GlobalSceneGraph,
    LocalSceneGraph,
    ScenePotentials,
    symbol_name,
)


def test_symbol_names() -> None:
    assert symbol_name("CounterTop") == "counter_top"
    assert symbol_name("TVStand") == "tv_stand"
    assert symbol_name("in front of") == "in_front_of"
    assert symbol_name("Glassbottle") == "glassbottle"


def test_local_round_trip_text_and_symbols() -> None:
    text = "detected(cup, l3). detected(cabinet, l3).\nrel(cup, in, cabinet).\n"
    g = LocalSceneGraph.from_text(text)
    assert g.location == "l3"
    assert g.objects == ("cabinet", "cup")
    assert g.relations == (("cup", "in", "cabinet"),)
    assert LocalSceneGraph.from_text(g.to_text()) == g
    assert LocalSceneGraph.from_symbols(g.to_symbols()) == g
    assert [str(s) for s in g.to_symbols()] == [
        "detected(cabinet,l3)",
        "detected(cup,l3)",
        "rel(cup,in,cabinet)",
    ]


def test_local_errors_carry_locations() -> None:
    with pytest.raises(
        KnowledgeError,
        match=r"^f\.lp:2:1-18: error: a local scene graph has one location",
    ):
        LocalSceneGraph.from_text(
            "detected(cup, l3).\ndetected(mug, l4).\n", path="f.lp"
        )
    with pytest.raises(
        KnowledgeError, match=r"^f\.lp:2:1-.*names `mug`, which is not detected"
    ):
        LocalSceneGraph.from_text(
            "detected(cup, l3).\nrel(mug, on, cup).\n", path="f.lp"
        )
    with pytest.raises(KBSyntaxError, match=r"^f\.lp:1:"):
        LocalSceneGraph.from_text("detected(cup l3).", path="f.lp")
    with pytest.raises(KnowledgeError, match="expected a ground fact"):
        LocalSceneGraph.from_text("detected(X, l3) :- thing(X).", path="f.lp")
    with pytest.raises(EngineError, match="not an ASP constant"):
        LocalSceneGraph("l1", ("CounterTop",))


def test_global_union_tells_instances_apart_by_location() -> None:
    a = LocalSceneGraph("l1", ("cup", "table"), (("cup", "on", "table"),))
    b = LocalSceneGraph("l2", ("cup", "cabinet"), (("cup", "in", "cabinet"),))
    g = GlobalSceneGraph().merge(a).merge(b).merge(a)  # a revisit adds nothing twice
    assert sorted(g.graph.nodes) == ["cabinet@l2", "cup@l1", "cup@l2", "table@l1"]
    assert sorted(g.graph.edges(keys=True)) == [
        ("cup@l1", "table@l1", "on"),
        ("cup@l2", "cabinet@l2", "in"),
    ]
    assert g.locations_of("cup") == ["l1", "l2"]
    assert g.relations_between("cabinet@l2", "cup@l2") == (("cup", "in", "cabinet"),)
    assert GlobalSceneGraph.union([a, b]).graph.edges == g.graph.edges
    back = GlobalSceneGraph.from_text(g.to_text())
    assert sorted(back.graph.edges(keys=True)) == sorted(g.graph.edges(keys=True))
    assert back.locals() == g.locals() == [a, b]


def test_global_rel3_needs_a_location_with_both() -> None:
    g = GlobalSceneGraph.from_text(
        "detected(cup, l1). detected(table, l1). rel(cup, on, table)."
    )
    assert list(g.graph.edges(keys=True)) == [("cup@l1", "table@l1", "on")]
    with pytest.raises(
        KnowledgeError,
        match=r"^<string>:1:41-60: error: `rel\(cup, on, table\)` has no location where both",
    ):
        GlobalSceneGraph.from_text(
            "detected(cup, l1). detected(table, l2). rel(cup, on, table)."
        )


def test_potentials_reader_and_pair() -> None:
    text = (
        'potential(cup, in, cabinet, "0.4").\n'
        'potential_cooccur(cabinet, cup, "0.5").\n'
        'potential_neither(cabinet, cup, "2.5").\n'
        'potential_without(cup, cabinet, "0.2").\n'
        'potential_without(cabinet, cup, "0.3").\n'
    )
    p = ScenePotentials.from_text(text)
    # with the relation: 0.4 * 2.5; without: co-occurrence 0.5 * 2.5; apart 0.2 * 0.3
    assert p.pair("cup", "cabinet", [("cup", "in", "cabinet")]) == pytest.approx(
        (1.0, 0.06)
    )
    assert p.pair("cup", "cabinet") == pytest.approx((1.25, 0.06))
    assert p.pair("cabinet", "cup") == pytest.approx((1.25, 0.06))
    assert p.pair("cup", "bed") is None
    assert str(p.spans[("potential_without", "cabinet", "cup")]) == "<string>:5:1-39"


def test_potentials_reader_errors() -> None:
    with pytest.raises(
        KnowledgeError, match=r"^p\.lp:2:1-.*potential `1.5` is not a probability"
    ):
        ScenePotentials.from_text(
            'potential(a, on, b, "0.1").\npotential(a, in, b, "1.5").\n', path="p.lp"
        )
    with pytest.raises(KnowledgeError, match=r"^p\.lp:2:1-.*given twice"):
        ScenePotentials.from_text(
            'potential_without(a, b, "0.1").\npotential_without(a, b, "0.2").\n',
            path="p.lp",
        )
    with pytest.raises(KnowledgeError, match="takes 3 arguments"):
        ScenePotentials.from_text('potential_without(a, "0.1").', path="p.lp")


def test_docstring_examples_hold() -> None:
    # The examples in the module docstrings are part of the documentation.
    import doctest

    import engine.markov
    import engine.scene_graph

    for module in (engine.markov, engine.scene_graph):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0, module.__name__


def test_potentials_file_that_is_not_utf8_is_located(tmp_path) -> None:
    # (a UnicodeDecodeError traceback before; now the knowledge files' reader)
    path = tmp_path / "p.lp"
    path.write_bytes(b'potential(cup, on, table, "0.5").\n% caf\xe9\n')
    with pytest.raises(KBSyntaxError, match=r"p.lp:2:6: error: invalid UTF-8 byte 0xe9"):
        ScenePotentials.load(path)
    with pytest.raises(EngineError, match="no such knowledge file"):
        ScenePotentials.load(tmp_path / "none.lp")


@pytest.mark.parametrize("cls", [LocalSceneGraph, GlobalSceneGraph])
def test_an_unknown_fact_in_a_scene_graph_is_an_error(cls: type) -> None:
    # `detcted(cup, l1).` was skipped without a word: the cup was never seen
    with pytest.raises(
        KnowledgeError,
        match=r"^f\.lp:2:1-17: error: unknown fact `detcted/2` in a scene graph(.|\n)*Did you mean `detected`",
    ):
        cls.from_text("detected(mug, l1).\ndetcted(cup, l1).\n", path="f.lp")
    # from_symbols still ignores other atoms (an answer set holds more)
    import clingo

    syms = [clingo.Function("detected", [clingo.Function("cup"), clingo.Function("l1")]),
            clingo.Function("seen", [clingo.Function("cup")]),
            # (review 16k, #3: a number or string atom raised clingo's RuntimeError)
            clingo.Number(3), clingo.String("x")]
    assert LocalSceneGraph.from_symbols(syms).objects == ("cup",)


@pytest.mark.parametrize("cls", [LocalSceneGraph, GlobalSceneGraph])
@pytest.mark.parametrize(
    ("fact", "end", "what"),
    [
        ('detected("Cup", l1).', 20, "object `Cup`"),
        ("detected(cup, 3).", 17, "location `3`"),
        ("detected(f(x), l1).", 19, r"object `f\(x\)`"),
    ],
)
def test_a_name_that_is_no_constant_is_located(cls: type, fact: str, end: int, what: str) -> None:
    # it was an EngineError from LocalSceneGraph's own check, with no file:line
    with pytest.raises(
        KnowledgeError, match=rf"^f\.lp:2:1-{end}: error: {what} of `detected` is not an ASP constant"
    ):
        cls.from_text(f"detected(mug, l1).\n{fact}\n", path="f.lp")


def test_a_relation_name_that_is_no_constant_is_located() -> None:
    with pytest.raises(KnowledgeError, match=r"^f\.lp:2:1-.*predicate `on top` of `rel`"):
        LocalSceneGraph.from_text('detected(cup, l1).\nrel(cup, "on top", cup).\n', path="f.lp")


@pytest.mark.parametrize("name", ["potential_cooccur", "potential_neither"])
def test_a_symmetric_potential_given_for_both_orders_is_given_twice(name: str) -> None:
    # images with both a and b (or with neither) are the same images as with
    # b and a: (a, b) and (b, a) are one entry, and pair() read whichever it
    # tried first, so the table depended on argument order
    text = f'{name}(a, b, "0.5").\n{name}(b, a, "0.1").\n'
    with pytest.raises(KnowledgeError) as err:
        ScenePotentials.from_text(text, path="p.lp")
    shown = str(err.value)
    assert shown.startswith(f"p.lp:2:1-{len(name) + 14}: error: `{name}(b, a, ...)` is given twice")
    assert f"`{name}(a, b, ...)` is the same pair" in shown
    assert f"p.lp:1:1-{len(name) + 14}: note: first given here" in shown


def test_without_and_relation_potentials_keep_their_direction() -> None:
    # without(a, b) (images with a and not b) differs from without(b, a), and
    # potential(a, on, b) from potential(b, on, a): both orders are allowed
    p = ScenePotentials.from_text(
        'potential_without(a, b, "0.2"). potential_without(b, a, "0.3").'
        'potential(a, on, b, "0.1"). potential(b, on, a, "0.4").'
    )
    assert p.without == {("a", "b"): 0.2, ("b", "a"): 0.3}
    assert p.together == {("a", "on", "b"): 0.1, ("b", "on", "a"): 0.4}
