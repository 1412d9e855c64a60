"""The shape of the library: no import cycles, imports only point down the layers, short modules.

The import graph is read from the source with :mod:`ast` (module-level imports and the
ones inside functions alike; ``from midsurf_lib.x import y`` counts as an import of
``midsurf_lib.x.y`` when that is a module, else of ``midsurf_lib.x``), so the checks do
not depend on what happens to be imported at run time.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "midsurf_lib"

#: Components from the bottom up. A module belongs to the component named by the longest
#: prefix of its dotted path (``midsurf_lib.`` left out); it may import its own
#: component and any component below it, never one above. The order follows the data
#: flow of DESIGN.md: geometry, datasets, features, scorers, decisions, shells, checks,
#: pictures, the experiment suite, the command line.
LAYERS = (
    ("", "errors", "io", "paths", "decision", "parallel"),  # foundations: no kit imports but these
    ("compose",),  # Algorithm 1 on edge lists
    ("brep",),  # STEP, OCP objects -> Model
    ("dataset",),  # the MidSurf format
    ("features",),  # Model -> PairFeatures (+ cache)
    ("synth",),  # generators writing MidSurf datasets (probe labels use feature geometry)
    ("metrics",),
    ("scorer",),  # MidSurfNet
    ("checkpoint",),
    ("evaluation",),
    ("train", "training_data"),
    ("baselines",),  # rule pipelines and learned scorers
    ("pipeline",),  # pair_step / pair_model: the main job
    ("midsurface",),  # groups -> shell mesh
    ("fea",),  # modal checks of the shell against the solid
    ("shellcheck",),  # the STEP -> checked shell chain
    ("teaching",),  # notebook helpers and example parts
    ("viz",),
    ("experiments",),
    ("realbench",),  # the real-part benchmark and its tables
    ("cli",),  # the `midsurf` command
)

#: Upward imports that exist today in modules other engineers own, each with who removes
#: it. The test fails on any upward import not listed here; an entry that no longer
#: exists is harmless (delete it when you see it gone).
KNOWN_UPWARD = {
}
#: Cycles that exist today in modules other engineers own (same rule as above).
KNOWN_CYCLES = {
}

MAX_LINES = 600
#: Modules over MAX_LINES that are still to be split, owned by other engineers this round.
KNOWN_LONG = {
}


def module_files() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph(files: dict[str, Path]) -> dict[str, set[str]]:
    """``{module: {kit modules it imports}}`` from every import statement in the source."""

    def resolve(name: str) -> str:
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for mod, path in files.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {resolve(a.name) for a in node.names if a.name.split(".")[0] == "midsurf_lib"}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative import
                    anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(anchor + ([base] if base else []))
                if base.split(".")[0] != "midsurf_lib":
                    continue
                for a in node.names:
                    full = f"{base}.{a.name}"
                    found.add(full if full in files else resolve(base))
        found.discard(mod)
        found.discard("")
        graph[mod] = found
    return graph


def strongly_connected(graph: dict[str, set[str]]) -> list[frozenset]:
    """Components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(frozenset(comp))
    return out


def layer_of(module: str) -> int:
    """Index in LAYERS of the component that holds ``module`` (longest prefix wins)."""
    name = module.removeprefix("midsurf_lib").removeprefix(".")
    best, best_len = None, -1
    for k, names in enumerate(LAYERS):
        for comp in names:
            if (name == comp or name.startswith(comp + ".") or comp == "" and name == "") and len(comp) > best_len:
                best, best_len = k, len(comp)
    if best is None:
        raise AssertionError(f"{module} is in no layer: add its package to LAYERS in {Path(__file__).name}")
    return best


FILES = module_files()
GRAPH = import_graph(FILES)


def test_the_graph_is_read():
    # a few edges the library certainly has, so a broken parser cannot pass the tests below
    assert "midsurf_lib.brep" in GRAPH["midsurf_lib.pipeline"]
    assert "midsurf_lib.features.compute" in GRAPH["midsurf_lib.features"]
    assert "midsurf_lib.pipeline" in GRAPH["midsurf_lib.cli.pairing"]  # an import inside a function
    assert len(FILES) > 80 and sum(map(len, GRAPH.values())) > 200


def test_no_import_cycles():
    cycles = [sorted(c) for c in strongly_connected(GRAPH) if c not in KNOWN_CYCLES]
    assert not cycles, f"import cycles: {cycles}"


def test_cycle_finder_finds_cycles():
    assert strongly_connected({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [frozenset("abc")]
    assert strongly_connected({"a": {"b"}, "b": set()}) == []


def test_every_module_has_a_layer():
    for mod in FILES:
        layer_of(mod)


def test_imports_point_down_the_layers():
    upward = [
        f"{a} ({LAYERS[layer_of(a)][0] or 'root'}) imports {b} ({LAYERS[layer_of(b)][0] or 'root'})"
        for a, targets in GRAPH.items()
        for b in sorted(targets)
        if layer_of(b) > layer_of(a) and (a, b) not in KNOWN_UPWARD
    ]
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_foundations_import_only_foundations():
    for mod, targets in GRAPH.items():
        if layer_of(mod) == 0:
            assert all(layer_of(t) == 0 for t in targets), (mod, targets)


@pytest.mark.parametrize("module", sorted(FILES))
def test_module_length_has_a_reason(module):
    path = FILES[module]
    n = len(path.read_text().splitlines())
    if n <= MAX_LINES or module in KNOWN_LONG:
        return
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    assert any(line.strip().startswith("Length:") for line in doc.splitlines()), (
        f"{path.relative_to(PACKAGE.parent)} has {n} lines (> {MAX_LINES}): split it, "
        "or say in its docstring why not (a line starting 'Length:')"
    )
