"""The direction of imports: mission file -> planning -> controller -> enactor <-> hybrid <->
robot/perception; inside planning, the checker apart from the synthesis, no presentation module,
and lazy package namespaces that export what they say. Checked on the source, so a stray import
fails here."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "src" / "assured"

FORBIDDEN = {
    "planning": {"enactor", "hybrid", "robot", "perception", "sim", "rig", "telemetry", "web"},
    "workspace": {"planning", "enactor", "hybrid", "robot", "perception", "sim", "rig", "web"},
    "robot": {"planning", "enactor", "sim", "rig", "hybrid", "web"},
    "perception": {"planning", "enactor", "sim", "hybrid", "robot", "rig", "web"},
    "hybrid": {"enactor", "sim", "perception", "rig", "web"},
    "enactor": {"sim", "robot", "perception", "rig", "web"},
    # the dashboard only watches: the running system never depends on it
    "rig": {"sim", "cli", "show", "web"},
    "sim": {"web"},
    "transport": {"planning", "enactor", "hybrid", "robot", "sim", "rig", "web"},
}

#: the modules every layer may share: they import nothing of the layers
SHARED = {"clock", "config", "errors", "faults", "geometry", "logs", "telemetry", "textfile",
          "_lazy"}


def imported_layers(path: Path) -> set[str]:
    """The ``assured.X`` subpackages a module imports (anywhere in it, lazily or not)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        for name in names:
            parts = name.split(".")
            if parts[0] == "assured" and len(parts) > 1:
                found.add(parts[1])
    return found


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_layers_import_only_downstream(layer: str) -> None:
    offenders = {
        str(path.relative_to(PACKAGE)): sorted(imported_layers(path) & FORBIDDEN[layer])
        for path in (PACKAGE / layer).rglob("*.py")
    }
    assert not {k: v for k, v in offenders.items() if v}, offenders


def test_planning_imports_no_heavy_dependency_at_module_level() -> None:
    # OpenCV, python-control, matplotlib and scipy (0.8 G instructions to import
    # scipy.sparse.csgraph, more than a small mission's whole check) stay out of the planning
    # layer's import time
    for path in (PACKAGE / "planning").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                module = node.module if isinstance(node, ast.ImportFrom) else node.names[0].name
                assert (module or "").split(".")[0] not in {"cv2", "control", "matplotlib",
                                                              "scipy"}, path


@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_modules_import_no_layer(name: str) -> None:
    assert imported_layers(PACKAGE / f"{name}.py") <= SHARED


def test_only_the_composition_root_and_the_runners_wire_parts_together() -> None:
    # building an Enactor over hybrid modules and a robot happens in rig/ (and in the simulated
    # runner through it), never inside a layer
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE).parts
        if relative[0] in {"rig", "enactor"} or path.name == "cli.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        calls = {node.func.id for node in ast.walk(tree)
                 if isinstance(node, ast.Call) and isinstance(node.func, ast.Name)}
        assert "Enactor" not in calls, f"{path.relative_to(PACKAGE)} builds an Enactor itself"


# ==================================================================================================
# The planning layer's own rules
# ==================================================================================================
def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and isinstance(node.test, ast.Name) and (
        node.test.id == "TYPE_CHECKING"
    )


def imported_modules(path: Path) -> set[str]:
    """The ``assured`` modules ``path`` imports when it runs (at module level or in a function;
    not under ``if TYPE_CHECKING:``, which never runs: the lazy package namespaces import there),
    each resolved to a module of the source tree (``from package import module`` counts the
    module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if is_type_checking(node):
            assert isinstance(node, ast.If)
            node.body = []
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{alias.name}" for alias in node.names}
    return {name for name in found if name in MODULES}


def reachable(start: str) -> set[str]:
    """Every module of the source tree that ``start`` imports, directly or through others."""
    seen: set[str] = set()
    todo = [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        todo += sorted(imported_modules(MODULES[name]) - seen)
        parent = name.rpartition(".")[0]  # importing a module runs its packages' __init__
        if parent in MODULES:
            todo.append(parent)
    return seen - {start}


def test_the_checker_imports_nothing_of_the_synthesis_nor_the_game_arena() -> None:
    checker = [n for n in MODULES if n.startswith("assured.planning.checker")]
    assert checker
    for name in checker:
        bad = sorted(
            m for m in reachable(name)
            if m.startswith("assured.planning.synthesis") or m == "assured.planning.game.arena"
        )
        assert not bad, f"{name} reaches {bad}"


PRESENTATION = ("matplotlib", "rich", "typer", "assured.show", "assured.cli")


def runtime_imports(path: Path) -> set[str]:
    """The modules imported when ``path`` is imported: statements at module level, in its
    top-level ``if``/``try`` blocks except ``if TYPE_CHECKING:`` (not in functions)."""
    found: set[str] = set()

    def visit(statements: list[ast.stmt]) -> None:
        for node in statements:
            if isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add(node.module)
            elif isinstance(node, ast.If):
                if not is_type_checking(node):
                    visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for handler in node.handlers:
                    visit(handler.body)
                visit(node.orelse)
                visit(node.finalbody)

    visit(ast.parse(path.read_text(encoding="utf-8")).body)
    return found


def test_planning_imports_no_presentation_module_at_module_level() -> None:
    offenders = {
        str(path.relative_to(PACKAGE)): sorted(
            m for m in runtime_imports(path)
            if any(m == p or m.startswith(f"{p}.") for p in PRESENTATION)
        )
        for path in (PACKAGE / "planning").rglob("*.py")
    }
    assert not {k: v for k, v in offenders.items() if v}, offenders


def test_importing_the_planning_layer_loads_no_presentation_module() -> None:
    """The same, at run time, through everything planning imports (a fresh interpreter)."""
    script = (
        "import importlib, pkgutil, sys\n"
        "import assured.planning as planning\n"
        "for info in pkgutil.walk_packages(planning.__path__, 'assured.planning.'):\n"
        "    importlib.import_module(info.name)\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {PRESENTATION!r}"
        f" or m in {PRESENTATION!r}))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]", done.stdout


def topic_packages() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("__init__.py")
                  if "attach(" in p.read_text(encoding="utf-8"))


def lazy_exports(path: Path) -> tuple[dict[str, str], dict[str, str]]:
    """``(type checking, lazy table)`` of a package ``__init__``: exported name -> the module
    (relative to the package) it comes from."""
    package = module_name(path)
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typed: dict[str, str] = {}
    lazy: dict[str, str] = {}
    for node in tree.body:
        if is_type_checking(node):
            assert isinstance(node, ast.If)
            for item in node.body:
                assert isinstance(item, ast.ImportFrom) and item.module, ast.dump(item)
                assert item.module.startswith(f"{package}."), item.module
                for alias in item.names:
                    assert alias.asname == alias.name, f"{alias.name}: re-export as itself"
                    typed[alias.name] = item.module.removeprefix(f"{package}.")
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Call) and getattr(
            node.value.func, "id", ""
        ) == "attach":
            table = ast.literal_eval(node.value.args[1])
            for module, names in table.items():
                for name in names:
                    assert name not in lazy, f"{name} is exported twice"
                    lazy[name] = module
    return typed, lazy


def test_there_are_topic_packages() -> None:
    names = {module_name(p) for p in topic_packages()}
    assert {"assured.planning.mission", "assured.planning.explain",
            "assured.planning.checker", "assured.planning.synthesis"} <= names


@pytest.mark.parametrize("path", topic_packages(), ids=module_name)
def test_type_checking_exports_equal_the_lazy_table_and_resolve(path: Path) -> None:
    typed, lazy = lazy_exports(path)
    assert typed == lazy
    # a submodule of the same name would replace the export once it is imported
    submodules = {p.stem for p in path.parent.glob("*.py")} | {
        p.parent.name for p in path.parent.glob("*/__init__.py")
    }
    assert not set(lazy) & submodules, sorted(set(lazy) & submodules)
    package = importlib.import_module(module_name(path))
    assert sorted(package.__all__) == sorted(lazy)
    assert dir(package) == sorted(lazy)
    for name, module in lazy.items():
        source = importlib.import_module(f"{module_name(path)}.{module}")
        assert getattr(package, name) is getattr(source, name), name


#: the perception modules that render the simulated world (the renderer itself, and the
#: benchmark harness that measures the detector on rendered frames)
RENDERING = {"synthetic.py", "evaluation.py"}


def test_perception_takes_the_tag_description_from_tags_not_from_the_renderer() -> None:
    for path in sorted((PACKAGE / "perception").glob("*.py")):
        if path.name in RENDERING:
            continue
        text = path.read_text(encoding="utf-8")
        assert "assured.perception.synthetic" not in text, (
            f"perception/{path.name} imports the simulator's renderer; the robot's tags are "
            "described in assured.perception.tags")
