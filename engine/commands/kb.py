"""``kbsdm kb``: add, remove and list the entities of a knowledge base.

New entities go to the generated file ``<KB>/learned.lp``; hand-written files
are never rewritten (see :mod:`engine.kb_edit`)::

    kbsdm kb add kb/dialog recipient dennis
    kbsdm kb remove kb/dialog recipient dennis
    kbsdm kb list kb/dialog [item] [--json]
"""

from __future__ import annotations

import argparse

from engine.commands import _json

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "kb",
        help="add, remove and list entities (saved to the KB's learned.lp)",
        description=__doc__.split("\n\n")[0],
    )
    actions = parser.add_subparsers(dest="kb_action", metavar="ACTION")
    for name, help_text, func in (
        ("add", "add the entity SORT(NAME) to KB/learned.lp", _add),
        ("remove", "remove an entity that kbsdm added", _remove),
    ):
        sub = actions.add_parser(name, help=help_text)
        sub.add_argument(
            "kb", metavar="KB", help="knowledge base folder (or a shipped name)"
        )
        sub.add_argument(
            "sort", metavar="SORT", help="a sort declared with `sort(SORT).`"
        )
        sub.add_argument("name", metavar="NAME", help="the entity, an ASP constant")
        sub.set_defaults(run=func)
    sub = actions.add_parser("list", help="list the entities of each sort")
    sub.add_argument(
        "kb", metavar="KB", help="knowledge base folder (or a shipped name)"
    )
    sub.add_argument("sort", metavar="SORT", nargs="?", help="only this sort")
    sub.add_argument("--json", action="store_true", help="print a JSON object")
    sub.set_defaults(run=_list)


def _root(spec: str):
    from engine.errors import EngineError
    from engine.knowledge import resolve_kb

    root = resolve_kb(spec)
    if not root.is_dir():
        raise EngineError(
            f"{spec} is not a knowledge base folder",
            hint="entities are edited in a KB folder",
        )
    return root


def _add(args: argparse.Namespace) -> int:
    from engine.kb_edit import add_entity, find_entity

    root = _root(args.kb)
    if add_entity(root, args.sort, args.name):
        print(f"added {args.sort}({args.name}) to {root / 'learned.lp'}")
    else:
        where = find_entity(root, args.sort, args.name)
        print(
            f"{args.sort}({args.name}) already exists"
            + (f" ({where.span})" if where else "")
            + "; nothing changed"
        )
    return 0


def _remove(args: argparse.Namespace) -> int:
    from engine.kb_edit import remove_entity

    root = _root(args.kb)
    remove_entity(root, args.sort, args.name)
    print(f"removed {args.sort}({args.name}) from {root / 'learned.lp'}")
    return 0


def _list(args: argparse.Namespace) -> int:
    from engine.kb_edit import list_entities
    from engine.repl import format_table

    entities = list_entities(_root(args.kb), args.sort)
    if args.json:
        print(_json.dumps(entities))
    else:
        print(
            format_table(
                ("sort", "entities"), [(s, ", ".join(n)) for s, n in entities.items()]
            )
        )
    return 0
