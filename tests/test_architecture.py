"""The layout holds: the core never loads an edge library, dependencies between subpackages go
one way, every error class is exported, and the project cites only files it contains."""

from __future__ import annotations

import ast
import inspect
import re
import subprocess
import sys
from pathlib import Path

import pytest

import footplan
from footplan import errors

ROOT = Path(__file__).parent.parent
SRC = ROOT / "src" / "footplan"

# Lower layers first; a module may import its own subpackage and any layer before it.
LAYERS = [
    {"_version", "errors"},
    {"extras"},
    {"kernels", "terrain"},
    {"scenario"},
    {"dynamics"},
    {"motion"},
    {"contact"},
    {"results"},
    {"planning"},
    {"analysis"},
    {"io"},
    {"viz"},
    {"sim"},
    {"viewer"},
    {"batch"},
    {"cli"},
]
CORE = ["scenario", "terrain", "dynamics", "motion", "contact", "results", "planning", "analysis"]
EDGE_LIBRARIES = ("typer", "rich", "matplotlib", "click")


def _layer(part: str) -> int:
    for i, names in enumerate(LAYERS):
        if part in names:
            return i
    raise AssertionError(f"footplan.{part} is in no layer of this test: add it")


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every footplan import in a source file (type-only ones included)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("footplan"):
            out.append((node.lineno, node.module))
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("footplan")]
    return out


def test_the_core_loads_no_edge_library():
    """Importing every core subpackage (and footplan itself) in a fresh interpreter loads
    neither the CLI's typer/rich nor matplotlib."""
    modules = ["footplan"] + [
        "footplan." + ".".join(p.relative_to(SRC).with_suffix("").parts)
        for sub in CORE
        for p in sorted((SRC / sub).glob("*.py"))
        if p.name != "__init__.py"
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        f"print(sorted(n for n in {EDGE_LIBRARIES!r} if n in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_dependencies_between_subpackages_go_one_way():
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).parts
        if rel == ("__init__.py",):
            continue  # the façade re-exports the public vocabulary
        own = rel[0].removesuffix(".py")
        for line, module in _imports(path):
            target = module.split(".")[1] if "." in module else "__init__"
            if target == own:
                continue
            if target == "__init__" or _layer(target) >= _layer(own):
                bad.append(f"{'/'.join(rel)}:{line} imports {module}")
    assert not bad, "\n".join(bad)


def test_no_module_reaches_into_another_modules_private_names():
    bad = []
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("footplan")
            ):
                bad += [
                    f"{path.relative_to(SRC)}:{node.lineno} {node.module}.{a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
    assert not bad, bad


def test_the_folders_answer_where_things_are():
    """Where is the step transition solved, where are the foot forces computed, where do I add
    a terrain feature: by folder and module name."""
    from footplan.contact.forces import net_force, split_dual
    from footplan.planning.transition import find_switch_exact
    from footplan.terrain.feature import TerrainFeature

    assert inspect.getsourcefile(find_switch_exact).endswith("planning/transition.py")
    assert inspect.getsourcefile(split_dual).endswith("contact/forces.py")
    assert inspect.getsourcefile(net_force).endswith("contact/forces.py")
    assert inspect.getsourcefile(TerrainFeature).endswith("terrain/feature.py")
    top = sorted(p.name for p in SRC.glob("*.py"))
    assert top == ["__init__.py", "_version.py", "errors.py", "extras.py"], top


def test_every_error_class_is_exported():
    classes = {
        name
        for name, obj in vars(errors).items()
        if inspect.isclass(obj) and issubclass(obj, FootplanError)
    }
    assert classes <= set(footplan.__all__), classes - set(footplan.__all__)
    for name in classes:
        assert getattr(footplan, name) is getattr(errors, name)


FootplanError = footplan.FootplanError

TEXT = [
    *SRC.rglob("*.py"),
    *(ROOT / "tests").glob("*.py"),
    *(ROOT / "benchmarks").glob("*"),
    *(ROOT / "examples").glob("*"),
    *(ROOT / "docs").glob("*.md"),
    ROOT / "README.md",
    ROOT / "Makefile",
]


# the name of the method brief that stays outside the repository (spelt so that this file,
# which is skipped below anyway, does not name it either)
OUTSIDE_BRIEF = "S" + "PEC"


@pytest.mark.parametrize("path", [p for p in TEXT if p.is_file()], ids=lambda p: p.name)
def test_the_project_cites_only_what_it_contains(path):
    """No reference to a document outside the repository; every ``examples/…`` and ``docs/…``
    file named exists; every ``docs/method.md §n`` cited is a section of it."""
    text = path.read_text(encoding="utf-8")
    if path.name == "test_architecture.py":
        return
    assert OUTSIDE_BRIEF not in text, (
        "cite docs/method.md or the paper, not a file outside the repo"
    )
    assert "../shared" not in text
    for name in re.findall(r"\b(?:examples|docs)/[\w./-]+\.(?:toml|yaml|json|csv|md|py)", text):
        assert (ROOT / name).is_file(), f"{path.name} names {name}, which does not exist"
    sections = set(re.findall(r"^## (\d+)\.", (ROOT / "docs" / "method.md").read_text(), re.M))
    for cited in re.findall(r"method\.md`*\)? §(\d+)", text):
        assert cited in sections, f"{path.name} cites docs/method.md §{cited}, which is not there"


# Exempt: typer commands (their parameters are the command line's options) and callbacks
# whose signature another library fixes; the numba kernels take plain arrays positionally.
_SIGNATURE_FIXED_ELSEWHERE = {"_show_warning"}


def _is_cli_command(node: ast.FunctionDef) -> bool:
    return node.name.endswith("_command")


def test_functions_take_keyword_only_arguments_past_four():
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if "kernels" in path.parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            if node.name in _SIGNATURE_FIXED_ELSEWHERE or _is_cli_command(node):
                continue
            positional = [
                a.arg
                for a in node.args.posonlyargs + node.args.args
                if a.arg not in ("self", "cls")
            ]
            if len(positional) > 4:
                offenders.append(f"{path.relative_to(SRC)}:{node.lineno} {node.name}")
    assert not offenders, "more than four positional parameters: " + ", ".join(offenders)
