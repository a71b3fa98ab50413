"""The package layers point down, and no module is shadowed by a re-export.

Layers, bottom to top (a module may import only from its own layer or below)::

    errors, budget, _validate, _keys, _registry, _atomic, the root package  ->  models
    ->  estimation  ->  planning  ->  theory  ->  sim  ->  report, plots
    ->  cli, __main__, interop, envs

Every module under ``src/infoacq`` is parsed with :mod:`ast`; every import counts, wherever
it is written: at module level, inside a function or class body (a deferred import is still
a dependency), and under ``if TYPE_CHECKING:``. A type-only import never runs, so it cannot
make an import-time cycle, but the annotation it serves still makes the importing module
depend on the imported package's types, so it must point down like any other import, and it
counts in the package-cycle check too. ``importlib.import_module("infoacq....")`` with a
literal name counts as an import.

Checked: (1) every module belongs to a layer; (2) no import points up; (3) the graph of
packages (an edge for every import between two different packages, all kinds) has no cycle,
which also catches cycles between packages of the same layer (e.g. ``errors`` and
``_validate``); (4) no package's modules import each other in a cycle at import time
(module-level runtime imports only: those are the cycles that break depending on which
module is imported first).
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import pytest

import infoacq

ROOT = "infoacq"

LAYERS: tuple[tuple[str, ...], ...] = (
    (
        ROOT,
        "_version",
        "errors",
        "budget",
        "_validate",
        "_keys",
        "_registry",
        "_atomic",
        "_parallel",
        "_lazy",
    ),
    ("models",),
    ("estimation",),
    ("planning",),
    ("theory",),
    ("sim",),
    ("report", "plots"),
    ("cli", "__main__", "interop", "envs"),
)
"""The layers, bottom first; the names are the packages (or modules) under ``infoacq``;
``infoacq`` itself is the root package's ``__init__``."""

LAYER_OF: dict[str, int] = {unit: i for i, units in enumerate(LAYERS) for unit in units}


@dataclass(frozen=True)
class Import:
    """One import of an ``infoacq`` module by another."""

    source: str
    target: str
    line: int
    kind: str  # "module" (runs at import time), "deferred" (in a function) or "type-only"

    def __str__(self) -> str:
        return f"{self.source}:{self.line} imports {self.target} ({self.kind})"


# --------------------------------------------------------------------------- the checker


def module_names(src: Path) -> dict[str, Path]:
    """Every module of the package at ``src / ROOT``: dotted name -> file."""
    out: dict[str, Path] = {}
    for path in sorted((src / ROOT).rglob("*.py")):
        parts = path.relative_to(src).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute name of ``from <level dots><name> import ...`` written in ``module``."""
    if level == 0:
        return name or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join([*base, name] if name else base)


def imports_of(module: str, path: Path, known: set[str]) -> list[Import]:
    """The imports of ``infoacq`` modules in one file, with where and how they happen."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found: list[Import] = []

    def add(target: str, line: int, kind: str) -> None:
        if target == ROOT or target.startswith(ROOT + "."):
            found.append(Import(module, target, line, kind))

    def visit(node: ast.AST, kind: str) -> None:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, kind)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, is_package, node.level, node.module)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                add(sub if sub in known else base, node.lineno, kind)
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute | ast.Name)
            and (node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id)
            == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            add(node.args[0].value, node.lineno, kind)
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                visit(child, "type-only")
            for child in node.orelse:
                visit(child, kind)
            return
        inner = (
            "deferred"
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            and kind == "module"
            else kind
        )
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(tree, "module")
    return list(dict.fromkeys(found))  # one entry per target of a statement


def unit_of(module: str) -> str:
    """The package (or top-level module) of ``infoacq`` that ``module`` belongs to."""
    parts = module.split(".")
    return ROOT if len(parts) == 1 else parts[1]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component with more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return out


def layer_violations(src: Path) -> list[str]:
    """Every breach of the layer rules by the package at ``src / ROOT``, one line each."""
    modules = module_names(src)
    known = set(modules)
    problems: list[str] = []
    edges: list[Import] = []
    for name, path in modules.items():
        if unit_of(name) not in LAYER_OF:
            problems.append(f"{name}: not in any layer; add {unit_of(name)!r} to LAYERS")
            continue
        edges += imports_of(name, path, known)
    packages: dict[str, set[str]] = {}
    runtime: dict[str, set[str]] = {}
    for imp in edges:
        src_unit, dst_unit = unit_of(imp.source), unit_of(imp.target)
        if dst_unit not in LAYER_OF:
            problems.append(f"{imp}: {imp.target} is not in any layer")
            continue
        if LAYER_OF[dst_unit] > LAYER_OF[src_unit]:
            problems.append(f"{imp}: points up ({src_unit} -> {dst_unit})")
        if src_unit != dst_unit:
            packages.setdefault(src_unit, set()).add(dst_unit)
        elif imp.kind == "module" and imp.target != imp.source:
            runtime.setdefault(imp.source, set()).add(imp.target)
    for cycle in _cycles(packages):
        problems.append(f"package cycle: {' <-> '.join(cycle)}")
    for cycle in _cycles(runtime):
        problems.append(f"import-time cycle of modules: {' <-> '.join(cycle)}")
    return problems


# --------------------------------------------------------------------------- the package

SRC = Path(infoacq.__file__).resolve().parents[1]


def test_every_import_of_the_package_points_down_and_no_packages_form_a_cycle() -> None:
    problems = layer_violations(SRC)
    assert not problems, "\n".join(problems)


def test_the_checker_sees_the_package() -> None:
    """Guard against a vacuous pass: the known downward imports are found."""
    modules = module_names(SRC)
    known = set(modules)
    found = {
        (unit_of(i.source), unit_of(i.target))
        for name, path in modules.items()
        for i in imports_of(name, path, known)
    }
    assert {("planning", "estimation"), ("sim", "planning"), ("theory", "planning")} <= found
    assert ("cli", ROOT) in found  # from . import __version__


def test_theory_is_pure() -> None:
    """``theory`` has no command line or terminal rendering (those belong to ``cli``)."""
    banned = {"argparse", "rich", "matplotlib"}
    for name, path in module_names(SRC).items():
        if unit_of(name) != "theory":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                roots = {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                roots = {node.module.split(".")[0]}
            else:
                continue
            assert not roots & banned, f"{name}:{node.lineno} imports {roots & banned}"


# --------------------------------------------------------------------------- the checker fails


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    base = {
        "__init__.py": "from .errors import ModelError\n",
        "errors.py": "class ModelError(Exception):\n    pass\n",
        "_validate.py": "from .errors import ModelError\n",
        "models/__init__.py": "",
        "models/robot.py": "from .._validate import ModelError\n",
        "planning/__init__.py": "from .tree import expand\n",
        "planning/tree.py": "from ..models import robot\n\ndef expand():\n    pass\n",
        "sim/__init__.py": "",
        "sim/episode.py": "from ..planning import expand\n",
        "cli.py": "from . import errors\n\ndef main():\n    from .sim import episode\n",
    }
    base.update(files)
    for rel, text in base.items():
        path = tmp_path / ROOT / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_a_clean_synthetic_tree_passes(tmp_path: Path) -> None:
    assert layer_violations(_tree(tmp_path, {})) == []


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("from ..sim.episode import run\n", "module"),
        ("def f():\n    from ..sim import episode\n", "deferred"),
        ("import infoacq.sim.episode\n", "module"),
        (
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
            "    from infoacq.sim.episode import Episode\n",
            "type-only",
        ),
        ("import importlib\nimportlib.import_module('infoacq.sim')\n", "module"),
    ],
)
def test_a_planted_upward_import_fails(tmp_path: Path, text: str, kind: str) -> None:
    problems = layer_violations(_tree(tmp_path, {"models/sensor.py": text}))
    assert len(problems) >= 1
    assert problems[0].startswith("infoacq.models.sensor:")
    assert f"({kind}): points up (models -> sim)" in problems[0]


def test_a_cycle_between_packages_of_one_layer_fails(tmp_path: Path) -> None:
    tree = _tree(tmp_path, {"errors.py": "def f():\n    from ._validate import x\n"})
    assert layer_violations(tree) == ["package cycle: _validate <-> errors"]


def test_an_import_time_cycle_inside_a_package_fails(tmp_path: Path) -> None:
    tree = _tree(
        tmp_path,
        {
            "planning/problem.py": "from .tree import expand\n",
            "planning/tree.py": "from .problem import P\n\ndef expand():\n    pass\n",
        },
    )
    assert layer_violations(tree) == [
        "import-time cycle of modules: infoacq.planning.problem <-> infoacq.planning.tree"
    ]
    # deferred, the same imports are not an import-time cycle
    tree = _tree(
        tmp_path,
        {"planning/tree.py": "def expand():\n    from .problem import P\n"},
    )
    assert layer_violations(tree) == []


def test_a_module_outside_the_layers_is_reported(tmp_path: Path) -> None:
    problems = layer_violations(_tree(tmp_path, {"gadgets/__init__.py": ""}))
    assert problems == ["infoacq.gadgets: not in any layer; add 'gadgets' to LAYERS"]


def test_relative_imports_resolve_to_the_right_module(tmp_path: Path) -> None:
    tree = _tree(tmp_path, {})
    known = set(module_names(tree))
    path = tree / ROOT / "cli.py"
    found = {(i.target, i.kind) for i in imports_of("infoacq.cli", path, known)}
    assert found == {("infoacq.errors", "module"), ("infoacq.sim.episode", "deferred")}
    path = tree / ROOT / "planning" / "__init__.py"
    assert [i.target for i in imports_of("infoacq.planning", path, known)] == [
        "infoacq.planning.tree"
    ]


# --------------------------------------------------------------------------- no shadowed modules


def shadowed_modules(package: str) -> list[str]:
    """The modules ``package.X`` that the package's attribute ``X`` does not give."""
    pkg = importlib.import_module(package)
    out = []
    for info in pkgutil.iter_modules(pkg.__path__):
        dotted = f"{package}.{info.name}"
        module = importlib.import_module(dotted)
        attribute = getattr(sys.modules[package], info.name, None)
        if not (isinstance(module, types.ModuleType) and attribute is module):
            out.append(f"{dotted} is shadowed by {attribute!r}")
    return out


PACKAGES = sorted(f"{ROOT}.{m.name}" for m in pkgutil.iter_modules(infoacq.__path__) if m.ispkg)


def test_the_shadowing_check_covers_planning_and_theory() -> None:
    assert {f"{ROOT}.planning", f"{ROOT}.theory"} <= set(PACKAGES)


@pytest.mark.parametrize("package", PACKAGES)
def test_import_of_every_module_gives_the_module(package: str) -> None:
    """``import infoacq.planning.X`` gives the module X, also as an attribute of the package
    (a re-exported function of the same name would shadow it), for every package."""
    assert list(pkgutil.iter_modules(importlib.import_module(package).__path__))
    assert shadowed_modules(package) == []


def test_a_re_export_that_shadows_its_module_is_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pkg = tmp_path / "shadowpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("from .rvi import rvi\nfrom .tree import expand\n")
    (pkg / "rvi.py").write_text("def rvi():\n    pass\n")
    (pkg / "tree.py").write_text("def expand():\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        problems = shadowed_modules("shadowpkg")
    finally:
        for name in [n for n in sys.modules if n.split(".")[0] == "shadowpkg"]:
            del sys.modules[name]
    assert len(problems) == 1 and problems[0].startswith("shadowpkg.rvi is shadowed by <function")
