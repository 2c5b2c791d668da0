"""No public name of a package is also the name of one of its submodules.

``analysis/__init__.py`` once re-exported the function ``sensitivity`` from the module
``analysis/sensitivity.py``: the package attribute ``analysis.sensitivity`` was then the function or the
module depending on the import order, and ``import analysis.sensitivity as m`` gave the function. A
re-exported name must not be a submodule name; a module holding a public function of the same name is
named after what it holds instead (``analysis/sensitivity_study.py``).
"""

from __future__ import annotations

import importlib
import importlib.util
import pathlib
import types

import pytest

PACKAGES = ("estimation", "analysis", "design")


def _is_own_submodule(package: types.ModuleType, name: str) -> bool:
    """Whether ``package.name`` is a module or subpackage found in the package's own directory.

    The origin is checked against the package's ``__path__`` because an editable install of another
    checkout can answer ``find_spec`` with a file that this checkout does not have.
    """
    spec = importlib.util.find_spec(f"{package.__name__}.{name}")
    if spec is None or spec.origin is None:
        return False
    origin = pathlib.Path(spec.origin).resolve()
    return any(pathlib.Path(location).resolve() in origin.parents for location in package.__path__)


@pytest.mark.parametrize("package_name", PACKAGES)
def test_no_public_name_is_also_a_submodule(package_name):
    package = importlib.import_module(package_name)
    collisions = [name for name in package.__all__ if _is_own_submodule(package, name)]
    assert not collisions, (
        f"{package_name}.__all__ names submodules of {package_name}: {collisions}; rename the module(s) "
        "after what they hold and keep the public name"
    )


@pytest.mark.parametrize("package_name", PACKAGES)
def test_no_public_attribute_is_a_module(package_name):
    """Every name in ``__all__`` is the re-exported object, never a submodule that shadowed it."""
    package = importlib.import_module(package_name)
    modules = [name for name in package.__all__ if isinstance(getattr(package, name), types.ModuleType)]
    assert not modules, f"{package_name}.__all__ names modules: {modules}"


def test_the_check_finds_a_collision():
    """The check itself: a package's own submodule is found, a missing one is not."""
    analysis = importlib.import_module("analysis")
    assert _is_own_submodule(analysis, "sensitivity_study")
    assert not _is_own_submodule(analysis, "sensitivity")
    assert not _is_own_submodule(analysis, "FLAT")
