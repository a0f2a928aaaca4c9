"""The package's import graph has no cycles (counting imports inside functions too), and the
libraries with side effects stay at the edges: only ``autoseg_sim.sim`` imports pybullet, only
``autoseg_sim.recording`` imports rerun."""
from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "autoseg_sim"


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(name: str, path: Path, modules) -> tuple[set[str], set[str]]:
    """(package modules, top-level third-party names) that ``name`` imports anywhere in its source."""
    internal, external = set(), set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                (internal if a.name.startswith("autoseg_sim") else external).add(
                    a.name if a.name.startswith("autoseg_sim") else a.name.split(".")[0])
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("autoseg_sim"):
                external.add(mod.split(".")[0])
                continue
            for a in node.names:
                internal.add(f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod)
    return {m for m in internal if m in modules and m != name}, external


def _graph():
    modules = _modules()
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def _cycles(G: dict[str, set[str]]) -> list[list[str]]:
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in G[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in G:
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_import_graph_has_no_cycles():
    G = {m: deps for m, (deps, _) in _graph().items()}
    assert "autoseg_sim.geometry.curvature" not in G["autoseg_sim.geometry.surface"] or \
        "autoseg_sim.geometry.surface" not in G["autoseg_sim.geometry.curvature"]
    assert _cycles(G) == []


def test_side_effect_libraries_stay_at_the_edges():
    for m, (_, ext) in _graph().items():
        if "pybullet" in ext or "pybullet_data" in ext:
            assert m.startswith("autoseg_sim.sim"), m
        if "rerun" in ext:
            assert m.startswith("autoseg_sim.recording"), m
