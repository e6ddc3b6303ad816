"""The layers of the project, enforced on every module's imports (parsed, not imported).

Layers, lowest first (docs/architecture.md draws them):

    rotorkernel < pipeline.errors/versions < study < plan < store < stages < execute < report
                < commands < {pipeline.cli, rotorpipe}

A module may import its own package and any lower layer, never a higher one. ``pipeline.cli``
and the ``rotorpipe`` API share the top layer and import neither each other. Every import
counts, also one inside a function. No two modules may import each other through any chain,
and no two packages either.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGES = ("rotorkernel", "pipeline", "rotorpipe")

#: The layers, lowest first: each a tuple of module prefixes (a prefix is a package or a module).
LAYERS = (
    ("rotorkernel",),
    ("pipeline", "pipeline.errors", "pipeline.versions"),
    ("pipeline.study",),
    ("pipeline.plan",),
    ("pipeline.store",),
    ("pipeline.stages",),
    ("pipeline.execute",),
    ("pipeline.report",),
    ("pipeline.commands",),
    ("pipeline.cli", "rotorpipe"),
)


def project_modules(root: Path) -> dict[str, Path]:
    """Every module of the project's packages under ``root``: dotted name -> file."""
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = f
    return mods


def _resolve(name: str, mods: dict[str, Path]) -> str | None:
    """The project module that ``name`` (a module, or a name inside one) refers to."""
    while name and name not in mods:
        name = name.rpartition(".")[0]
    return name or None


def _targets(node: ast.AST, package: str) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            module = ".".join(base + ([node.module] if node.module else []))
        else:
            module = node.module or ""
        return [module] + [f"{module}.{a.name}" for a in node.names]
    return []


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports anywhere in its source."""
    graph: dict[str, set[str]] = {}
    for mod, path in mods.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            for t in _targets(node, package):
                if t.split(".")[0] in PACKAGES:
                    r = _resolve(t, mods)
                    # ``from .figures import x`` names the package and its module; the package is
                    # reached through the module, so the module is the import that counts
                    if r is not None and r != mod and not mod.startswith(r + "."):
                        found.add(r)
        graph[mod] = found
    return graph


#: Prefixes that place only the module of that name (``pipeline``'s own ``__init__``), not those below it.
EXACT = {"pipeline"}


def layer(mod: str) -> tuple[int, str]:
    """(layer index, the prefix that placed ``mod``): the longest matching prefix wins."""
    best = None
    for i, prefixes in enumerate(LAYERS):
        for pre in prefixes:
            below = mod.startswith(pre + ".") and pre not in EXACT
            if (mod == pre or below) and (best is None or len(pre) > len(best[1])):
                best = (i, pre)
    if best is None:
        raise KeyError(mod)
    return best


def forbidden_imports(graph: dict[str, set[str]]) -> list[str]:
    """Each import that goes up a layer, or across to another package of the same layer."""
    bad = []
    for mod, targets in sorted(graph.items()):
        (i, pre) = layer(mod)
        for t in sorted(targets):
            (j, tpre) = layer(t)
            if j > i:
                bad.append(f"{mod} imports {t}: layer {LAYERS[j][0]} is above {LAYERS[i][0]}")
            elif j == i and tpre != pre and pre != "pipeline" and tpre != "pipeline":
                bad.append(f"{mod} imports {t}: {pre} and {tpre} share a layer and import neither each other")
    return bad


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (a list that starts and ends on the same node), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state and (c := visit(m)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state and (c := visit(n)):
            return c
    return None


def package_of(mod: str) -> str:
    """The package that owns ``mod``: ``pipeline.<package>`` (subpackages included), a top-level
    module of ``pipeline`` itself, or else the top-level package (``rotorkernel``, ``rotorpipe``)."""
    parts = mod.split(".")
    return ".".join(parts[:2]) if parts[0] == "pipeline" else parts[0]


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for mod, targets in graph.items():
        a = package_of(mod)
        out.setdefault(a, set()).update(package_of(t) for t in targets if package_of(t) != a)
    return out


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph(project_modules(REPO))


def test_every_module_has_a_layer(graph):
    assert len(graph) > 60  # the parse found the project
    unplaced = []
    for mod in graph:
        try:
            layer(mod)
        except KeyError:
            unplaced.append(mod)
    assert not unplaced, f"modules in no layer (add their package to LAYERS): {unplaced}"


def test_no_import_goes_up_a_layer(graph):
    bad = forbidden_imports(graph)
    assert not bad, "\n".join(bad)


def test_no_import_cycle_between_modules(graph):
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_no_import_cycle_between_packages(graph):
    packages = package_graph(graph)
    assert {"pipeline.study", "pipeline.stages", "pipeline.report", "rotorkernel"} <= set(packages)
    cycle = find_cycle(packages)
    assert cycle is None, " -> ".join(cycle)


def test_a_new_top_level_module_of_pipeline_has_no_layer_until_placed():
    with pytest.raises(KeyError):
        layer("pipeline.newthing")
    assert layer("pipeline") == (1, "pipeline") and layer("pipeline.report.figures.style") == (7, "pipeline.report")


def test_the_checks_catch_a_planted_upward_import_and_cycle(tmp_path):
    """A store module importing the report, and two study modules importing each other, are caught."""
    for pkg in ("rotorkernel", "rotorpipe", "pipeline", "pipeline/store", "pipeline/study", "pipeline/report"):
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        (tmp_path / pkg / "__init__.py").write_text('"""x"""\n')
    (tmp_path / "pipeline/report/table.py").write_text("X = 1\n")
    (tmp_path / "pipeline/store/layout.py").write_text("def f():\n    from ..report.table import X\n    return X\n")
    (tmp_path / "pipeline/study/a.py").write_text("from . import b\n")
    (tmp_path / "pipeline/study/b.py").write_text("from pipeline.study.a import *\n")
    planted = import_graph(project_modules(tmp_path))
    assert forbidden_imports(planted) == [
        "pipeline.store.layout imports pipeline.report.table: layer pipeline.report is above pipeline.store"]
    assert find_cycle(planted) in (["pipeline.study.a", "pipeline.study.b", "pipeline.study.a"],
                                   ["pipeline.study.b", "pipeline.study.a", "pipeline.study.b"])
