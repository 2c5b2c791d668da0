"""The package layout keeps its promises: import direction, no prints, public names exported."""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAYERS = {"estimation": 0, "analysis": 1, "design": 2}


def _python_files(package: str) -> list[pathlib.Path]:
    return sorted((ROOT / package).glob("*.py"))


def _imported_packages(path: pathlib.Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_imports_point_down_only(package):
    """design -> analysis -> estimation, never back."""
    for path in _python_files(package):
        for name in _imported_packages(path) & set(LAYERS):
            assert LAYERS[name] <= LAYERS[package], f"{path.relative_to(ROOT)} imports {name}"


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_no_print_or_star_import_in_library_code(package):
    for path in _python_files(package):
        if path.name.startswith("cli"):
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id != "print", f"print() in {path.relative_to(ROOT)}:{node.lineno}"
            if isinstance(node, ast.ImportFrom):
                assert all(a.name != "*" for a in node.names), f"star import in {path.relative_to(ROOT)}"


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_public_names_resolve_and_are_documented(package):
    module = importlib.import_module(package)
    for name in module.__all__:
        obj = getattr(module, name)
        if callable(obj):
            assert obj.__doc__, f"{package}.{name} has no docstring"


def test_estimation_public_api_names():
    import estimation

    for name in ("Trial", "identify", "HingeAxisProblem", "AxisEstimate", "EstimationOptions", "NoiseModel"):
        assert name in estimation.__all__


#: Imported where they are used, not with the packages: together they added about 0.9 s to every
#: command line call (``hingeaxis --help`` took 1.8 s), python-control alone 0.7 s, as it imports
#: matplotlib.pyplot.
DEFERRED_IMPORTS = ("control", "matplotlib", "scipy.stats", "scipy.signal", "scipy.spatial")


def test_the_command_line_starts_without_the_deferred_imports():
    """A fresh interpreter that imports the command line (all three packages) loads none of them."""
    code = (
        "import sys, design.cli\n"
        f"names = {DEFERRED_IMPORTS!r}\n"
        "loaded = [m for m in sys.modules if any(m == n or m.startswith(n + '.') for n in names)]\n"
        "print(' '.join(sorted(loaded)))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert done.stdout.split() == []


@pytest.mark.parametrize("package", sorted(LAYERS))
def test_each_package_carries_the_type_marker(package):
    """PEP 561: ``py.typed`` in each package, and in an installed (not editable) distribution too."""
    assert (ROOT / package / "py.typed").is_file()
    files = importlib.metadata.files("hingeaxis") or []
    installed = {str(path) for path in files}
    if not any(name.startswith(f"{package}/") for name in installed):
        pytest.skip("hingeaxis is installed in editable mode: its files are the source tree's")
    assert f"{package}/py.typed" in installed
