"""Build the API reference of ``midsurf_lib`` from its docstrings with pdoc (``make docs``).

Usage::

    python docs/build_api.py [--out docs/api]

Every module of the package is documented, found by walking the package folders at build
time, so modules that move into new subpackages are picked up without editing this file.
pdoc follows a package's ``__all__`` when it lists submodules: a module that ``__all__``
leaves out (``midsurf_lib/__init__.py`` exports only ``MidSurfError``) would be missing,
so such modules are passed to pdoc by name, and the ones pdoc reaches by itself are not
passed again (pdoc warns about a module added twice).

Names a package serves lazily through a module ``__getattr__`` (``midsurf_lib.viz``) are
resolved before pdoc reads the package, because pdoc only sees names in the module's
``__dict__`` and warns about the others.

pdoc prints its warnings ("Warn: ...") to standard error; ``make docs`` fails when any
line there mentions a warning. Docstrings are read as numpydoc.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

PACKAGE = "midsurf_lib"


def _auto_included(name: str) -> bool:
    """Whether pdoc documents module ``name`` by itself as a submodule of its parent."""
    parent_name, _, leaf = name.rpartition(".")
    parent = importlib.import_module(parent_name)
    parent_all = getattr(parent, "__all__", None)
    if parent_all is None:
        return not leaf.startswith("_")
    return leaf in parent_all


def module_specs(package: str = PACKAGE) -> list[str]:
    """Module names to hand to pdoc so that every public module is documented once.

    >>> module_specs()[0]
    'midsurf_lib'
    """
    root = importlib.import_module(package)
    names = [m.name for m in pkgutil.walk_packages(root.__path__, f"{package}.")]
    public = [n for n in names if not any(part.startswith("_") for part in n.split("."))]
    return [package] + [n for n in sorted(public) if not _auto_included(n)]


def resolve_lazy_names(module_names: list[str]) -> None:
    """Bind the names a module serves through ``__getattr__`` so pdoc can document them."""
    for name in module_names:
        module = importlib.import_module(name)
        lazy = getattr(module, "__getattr__", None)
        if lazy is None:
            continue
        for attr in getattr(module, "__all__", ()):
            if attr not in vars(module):
                setattr(module, attr, lazy(attr))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/api", help="output folder (default docs/api)")
    parser.add_argument("--package", default=PACKAGE, help=f"package to document (default {PACKAGE})")
    args = parser.parse_args(argv)
    specs = module_specs(args.package)
    root = importlib.import_module(args.package)
    packages = [m.name for m in pkgutil.walk_packages(root.__path__, f"{args.package}.") if m.ispkg]
    resolve_lazy_names([args.package, *packages])
    from pdoc.__main__ import cli

    print(f"pdoc: {len(specs)} module specs from {args.package} -> {args.out}", file=sys.stdout)
    cli(["--docformat", "numpy", "--output-directory", str(Path(args.out)), *specs])


if __name__ == "__main__":
    main()
