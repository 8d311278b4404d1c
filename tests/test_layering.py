"""The package layering: no module imports upward, no import cycles, the torch-free parts stay
torch-free (docs/ARCHITECTURE.md, "Layers").

Every ``import`` statement of every module of ``drlth/`` counts, those inside function bodies
included (read with :mod:`ast`, nothing is imported). A module may import modules of its own
layer and of the layers below it (:data:`LAYERS`, bottom first), except for the pairs of
:data:`FORBIDDEN`. :data:`TORCH_FREE` packages import no torch anywhere; the
:data:`TORCH_LAZY` ones only inside functions (for tensors they are given). A fresh interpreter
checks the same at run time for the entry points that promise it (:data:`RUNTIME`).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "drlth"

#: Bottom first. A module belongs to the longest prefix listed (``drlth`` alone is the package's
#: ``__init__``); it may import its own layer and the layers below.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "drlth",
        "drlth.errors",
        "drlth.config",
        "drlth.paths",
        "drlth.seeds",
        "drlth.checkpoint",
        "drlth.onnxrt",
    ),
    ("drlth.history",),
    ("drlth.maps",),
    ("drlth.sim",),
    ("drlth.envs",),
    ("drlth.planners",),
    ("drlth.models",),
    ("drlth.perception",),
    ("drlth.rl",),
    ("drlth.policies",),
    ("drlth.eval",),
    ("drlth.deploy",),
    ("drlth.bench",),
    ("drlth.cli",),
)

#: (importer prefix, imported prefix) pairs that the order alone would allow.
FORBIDDEN: tuple[tuple[str, str], ...] = (
    # models never import gymnasium or the simulator (DESIGN.md section 2)
    *(("drlth.models", p) for p in ("gymnasium", "drlth.maps", "drlth.sim", "drlth.envs")),
    ("drlth.models", "drlth.planners"),
    # evaluation and deployment get their policies through the seam (drlth.policies) only
    *((a, b) for a in ("drlth.eval", "drlth.deploy") for b in ("drlth.rl", "drlth.models")),
    *((a, b) for a in ("drlth.cli.eval", "drlth.cli.deploy") for b in ("drlth.rl", "drlth.models")),
)

#: Packages that never import torch, not even inside a function.
TORCH_FREE = (
    "drlth.errors",
    "drlth.onnxrt",
    "drlth.config",
    "drlth.paths",
    "drlth.seeds",
    "drlth.maps",
    "drlth.sim",
    "drlth.envs",
    "drlth.planners",
    "drlth.perception.data",
)
#: Packages that import torch only inside functions (never when they are imported).
TORCH_LAZY = ("drlth.checkpoint", "drlth.history", "drlth.policies")

#: Allowed import cycles, each a set of modules (the simulator's part of issue 17 removes it).
KNOWN_CYCLES: tuple[frozenset[str], ...] = (frozenset({"drlth.sim.scenario", "drlth.sim.towns"}),)

#: Code run in a fresh interpreter -> modules it must not have imported.
RUNTIME: dict[str, tuple[str, tuple[str, ...]]] = {
    "simulator-and-envs": (
        "import drlth.envs, drlth.sim.world, drlth.maps\n"
        "env = drlth.envs.make('DRLTH/Town02-Task1-v0'); env.reset(seed=0)\n",
        ("torch",),
    ),
    "maps-and-their-command": ("import drlth.maps, drlth.cli.maps\n", ("torch",)),
    "deploy-core": (
        "import drlth.deploy.navigator, drlth.deploy.safety, drlth.deploy.watchdog\n"
        "import drlth.deploy.bag, drlth.deploy.convert, drlth.deploy.runtime\n"
        "import drlth.deploy.simlink, drlth.deploy.suite, drlth.deploy.ros2\n"
        "import drlth.deploy.foxglove\n",
        ("torch",),
    ),
    "policy-seam-and-planners": (
        "import drlth.policies, drlth.planners, drlth.checkpoint, drlth.history, drlth.seeds\n"
        "drlth.policies.make_policy('dwa')\n",
        ("torch",),
    ),
    "perception-data-formats": ("import drlth.perception.data\n", ("torch",)),
    "models-and-onnx-export": (
        "import drlth.models, drlth.models.checkpoint, drlth.deploy.onnx_export\n",
        ("gymnasium", "drlth.sim", "drlth.envs", "drlth.maps"),
    ),
}


# ---------------------------------------------------------------------------- the checker
def module_name(path: Path, root: Path = PACKAGE) -> str:
    """``drlth/sim/world.py`` -> ``drlth.sim.world``; a package's ``__init__`` is the package."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(source: str, module: str, is_package: bool) -> list[tuple[str, int, bool]]:
    """(imported name, line, lazy) of every import statement of ``source``; lazy: inside a
    function body or an ``if TYPE_CHECKING:`` block (not run when the module is imported).

    ``from a import b`` gives ``a.b`` (``b`` may be a module); relative imports are resolved
    against ``module``.
    """
    pkg = module if is_package else module.rpartition(".")[0]
    out: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import):
                out.extend((a.name, child.lineno, in_function) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parent = pkg.split(".")[: len(pkg.split(".")) - child.level + 1]
                    base = ".".join(parent + ([child.module] if child.module else []))
                out.extend((f"{base}.{a.name}", child.lineno, in_function) for a in child.names)
            func = isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            visit(child, in_function or func or _type_checking(child))

    visit(ast.parse(source), False)
    return out


def _type_checking(node: ast.AST) -> bool:
    """An ``if TYPE_CHECKING:`` block (its imports do not run when the module is imported)."""
    if not isinstance(node, ast.If):
        return False
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def scan(root: Path = PACKAGE) -> dict[str, list[tuple[str, int, bool]]]:
    """Module name -> its imports (:func:`imports_of`), for every module under ``root``."""
    return {
        module_name(p, root): imports_of(p.read_text(), module_name(p, root), p.stem == "__init__")
        for p in sorted(root.rglob("*.py"))
    }


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def layer_of(name: str, layers=LAYERS) -> int | None:
    """Index of the layer of module ``name`` (its longest listed prefix), None if unlisted."""
    best, depth = None, -1
    for i, layer in enumerate(layers):
        for prefix in layer:
            member = name == prefix if "." not in prefix else _under(name, prefix)
            if member and prefix.count(".") > depth:
                best, depth = i, prefix.count(".")
    return best


def _resolve(name: str, modules) -> str:
    """The module an imported name refers to (``drlth.sim.world.World`` -> the module)."""
    while name not in modules and "." in name:
        name = name.rpartition(".")[0]
    return name


def violations(graph, layers=LAYERS, forbidden=FORBIDDEN, torch_free=(), torch_lazy=()):
    """Human-readable layering violations of a module graph (:func:`scan`'s form)."""
    out = []
    for mod, imps in sorted(graph.items()):
        src = layer_of(mod, layers)
        if src is None:
            out.append(f"{mod}: not in any layer (add it to LAYERS)")
            continue
        for name, line, in_function in imps:
            target = _resolve(name, graph)
            where = f"{mod}:{line} imports {target}"
            if _under(target, "torch"):
                if any(_under(mod, p) for p in torch_free):
                    out.append(f"{where}: this package never imports torch")
                elif not in_function and any(_under(mod, p) for p in torch_lazy):
                    out.append(f"{where} at import time: only inside functions here")
            for a, b in forbidden:
                if _under(mod, a) and _under(target, b):
                    out.append(f"{where}: {a} must not import {b}")
            if not _under(target, "drlth") or target not in graph:
                continue
            dst = layer_of(target, layers)
            if dst is not None and dst > src:
                out.append(f"{where}: upward ({layers[src][0]} is below {layers[dst][0]})")
    return out


def cycles(graph) -> list[frozenset[str]]:
    """The import cycles (strongly connected components of more than one module) of a graph,
    function-body imports included."""
    adj = {
        m: sorted({_resolve(n, graph) for n, _, _ in imps} & set(graph) - {m})
        for m, imps in graph.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[frozenset[str]] = []

    def strongconnect(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in adj[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(frozenset(comp))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(adj) + 100))
    for v in sorted(adj):
        if v not in index:
            strongconnect(v)
    return found


# ---------------------------------------------------------------------------- the tree
GRAPH = scan()


VIOLATIONS = violations(GRAPH, torch_free=TORCH_FREE, torch_lazy=TORCH_LAZY)


@pytest.mark.parametrize("package", sorted({".".join(m.split(".")[:2]) for m in GRAPH}))
def test_no_module_imports_upward(package):
    bad = [v for v in VIOLATIONS if _under(v.split(":")[0], package)]
    assert not bad, "\n".join(bad)


def test_no_import_cycles():
    new = [sorted(c) for c in cycles(GRAPH) if c not in KNOWN_CYCLES]
    assert not new, f"import cycles: {new}"


@pytest.mark.parametrize("case", sorted(RUNTIME))
def test_runtime_imports(case):
    code, banned = RUNTIME[case]
    code += (
        "import sys\n"
        f"bad = sorted(m for m in sys.modules if m.startswith({banned!r}))\n"
        "print(' '.join(bad))\n"
    )
    # (no timeout: with an empty Numba cache the env's kernels compile first, minutes)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"{case} imported {out.stdout.strip()}"


# ---------------------------------------------------------------------------- the checker itself
SYNTHETIC = (("drlth", "drlth.errors"), ("drlth.sim",), ("drlth.models",), ("drlth.rl",))


def _graph(edges: dict[str, list[str]], in_function: bool = False):
    return {m: [(t, 1, in_function) for t in ts] for m, ts in edges.items()}


@pytest.mark.parametrize(
    "edges, in_function, expected",
    [
        ({"drlth.rl.a": ["drlth.sim.b"], "drlth.sim.b": []}, False, []),
        ({"drlth.sim.b": ["drlth.rl.a"], "drlth.rl.a": []}, False, ["upward"]),
        ({"drlth.sim.b": ["drlth.rl.a.f"], "drlth.rl.a": []}, True, ["upward"]),  # lazy, too
        ({"drlth.models.m": ["drlth.sim.b"], "drlth.sim.b": []}, False, ["must not import"]),
        ({"drlth.sim.b": ["torch.nn"]}, True, ["never imports torch"]),
        ({"drlth.rl.a": ["torch"]}, False, []),
        ({"drlth.x.y": []}, False, ["not in any layer"]),
    ],
)
def test_checker_on_a_synthetic_graph(edges, in_function, expected):
    bad = violations(
        _graph(edges, in_function),
        SYNTHETIC,
        (("drlth.models", "drlth.sim"),),
        torch_free=("drlth.sim",),
    )
    assert len(bad) == len(expected) and all(e in b for e, b in zip(expected, bad)), bad


def test_checker_finds_cycles_through_function_bodies():
    g = _graph({"drlth.a": ["drlth.b"], "drlth.b": ["drlth.c"], "drlth.c": []})
    assert cycles(g) == []
    g["drlth.c"] = [("drlth.a.thing", 9, True)]  # a lazy import closes the loop
    assert cycles(g) == [frozenset({"drlth.a", "drlth.b", "drlth.c"})]


def test_scan_reads_relative_and_lazy_imports(tmp_path):
    pkg = tmp_path / "drlth" / "sub"
    pkg.mkdir(parents=True)
    (tmp_path / "drlth" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("from .mod import f\n")
    (pkg / "mod.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import numpy\n"
        "def f():\n    from ..other import g\n    import torch\n"
    )
    g = scan(tmp_path / "drlth")
    assert g["drlth.sub"] == [("drlth.sub.mod.f", 1, False)]
    assert g["drlth.sub.mod"] == [
        ("typing.TYPE_CHECKING", 1, False),
        ("numpy", 3, True),
        ("drlth.other.g", 5, True),
        ("torch", 6, True),
    ]
