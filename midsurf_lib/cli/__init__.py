"""The ``midsurf`` command, one module per command group, imported statically::

    midsurf info PART.step              describe a STEP solid (faces, adjacency, sizes, wall thickness)
    midsurf data stats DIR              Table-1 statistics of a MidSurf-format folder
    midsurf data generate / audit       synthetic benchmark                    (cli/data.py)
    midsurf features build DIR          pair-feature cache                     (cli/features.py)
    midsurf pair / evaluate / demo      the learned scorer on parts and splits (cli/pairing.py)
    midsurf train                       train MidSurfNet                       (cli/training.py)
    midsurf experiments run / figures   the paper's comparison suite           (cli/experiments.py)
    midsurf midsurface / modal          shell meshes and their modal check     (cli/shell.py)

Every command module imports only the standard library and light kit modules at the
top; the heavy libraries (OpenCASCADE, cadquery, torch, pyvista, gmsh) are imported
inside the command handlers, so ``midsurf --help`` starts in a fraction of a second
(``benchmarks/bench_startup.py``).
"""

from midsurf_lib.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
