"""The import graph of the ``dynfrac`` package, function-level imports included, and its cycles.

    python benchmarks/import_graph.py [--edges]

Prints module sizes (lines), every strongly connected component with more than one module (an import
cycle, however hidden), and exits 1 if there is one. Module-to-package edges count as edges to the
package's ``__init__``; ``from . import x`` resolves to the submodule x where one exists.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "dynfrac"


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts}


def resolve(mod: str, is_pkg: bool, node: ast.ImportFrom | ast.Import, known: dict) -> list[str]:
    out = []
    if isinstance(node, ast.Import):
        for a in node.names:
            if a.name.split(".")[0] == "dynfrac":
                out.append(a.name)
        return out
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    if node.level:
        base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    if target.split(".")[0] != "dynfrac":
        return out
    for a in node.names:
        sub = f"{target}.{a.name}"
        out.append(sub if sub in known else target)
    return out


def graph() -> dict[str, set[str]]:
    known = modules()
    g: dict[str, set[str]] = {m: set() for m in known}
    for m, p in known.items():
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                if isinstance(node, ast.ImportFrom) and node.module == "__future__":
                    continue
                for t in resolve(m, p.name == "__init__.py", node, known):
                    while t not in known and "." in t:
                        t = t.rsplit(".", 1)[0]
                    if t in known and t != m:
                        g[m].add(t)
    return g


def cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of size > 1 (Tarjan), package __init__ edges excluded: importing a
    submodule always runs its package's __init__, which re-exports — that is not a design cycle."""
    idx, low, stack, on, out, n = {}, {}, [], set(), [], [0]

    def edges(v):
        return [w for w in g[v] if not (v.startswith(w + ".") or w.startswith(v + "."))]

    def visit(v):
        idx[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges(v):
            if w not in idx:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], idx[w])
        if low[v] == idx[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in idx:
            visit(v)
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    g = graph()
    sizes = {m: len(p.read_text().splitlines()) for m, p in modules().items()}
    print(f"{len(g)} modules, {sum(sizes.values())} lines; largest:")
    for m, n in sorted(sizes.items(), key=lambda kv: -kv[1])[:12]:
        print(f"  {n:5d}  {m}")
    if "--edges" in argv:
        for m in sorted(g):
            print(m, "->", ", ".join(sorted(g[m])))
    cyc = cycles(g)
    for c in cyc:
        print("cycle:", " <-> ".join(c))
    print(f"{len(cyc)} import cycle(s)")
    return 1 if cyc else 0


if __name__ == "__main__":
    sys.exit(main())
