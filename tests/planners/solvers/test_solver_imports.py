"""planners/solvers imports only the model types, numpy and scipy (STYLE.md, module boundaries).

(And threadpoolctl, which pins BLAS to one thread in work-clock solves, and
Ray, which parallel.use_cluster imports to run worker pools on a cluster.)
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

SOLVERS = Path(__file__).resolve().parents[3] / "planners" / "solvers"
ALLOWED = ("engine.model", "engine.belief", "engine.errors", "engine.spaces", "planners.policy",
           "planners.solvers", "numpy", "scipy", "torch", "threadpoolctl", "ray", "__future__")
STDLIB_OK = set(sys.stdlib_module_names)
FORBIDDEN = ("clingo", "problog", "engine.compile", "engine.asp")


def test_solver_sources_import_only_the_allowed_modules() -> None:
    files = sorted(SOLVERS.rglob("*.py"))
    assert files
    for f in files:
        text = f.read_text()
        for bad in FORBIDDEN:
            assert f"import {bad}" not in text and f"from {bad}" not in text, (f, bad)
        for node in ast.walk(ast.parse(text)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                ok = n.split(".")[0] in STDLIB_OK or any(n == p or n.startswith(p + ".") for p in ALLOWED)
                assert ok, f"{f.name} imports {n}"
