"""Thin-walled test parts for the FEA check: a solid STEP and its exact mid-surface.

Each part comes as a cadquery solid (for the solid reference) and a structured
triangulation of its mid-surface (the shell model a perfect mid-surface builder would
produce), so tests and benchmarks compare shell and solid without running the pairing
pipeline. All lengths in millimetres.

- plate ``L x W x t``: box ``[0, L] x [0, W] x [0, t]``; mid-plane ``z = t/2``.
- L-bracket: horizontal flange ``[0, L] x [0, W] x [0, t]`` joined to a vertical flange
  ``[0, t] x [0, W] x [0, H]``; mid-surfaces ``z = t/2`` and ``x = t/2`` meeting on the
  line ``x = z = t/2``.
- open box ``A x B x C``, wall ``t``, open at the top (cadquery ``shell(-t)``); mid-
  surfaces: bottom at ``z = t/2`` and four walls at ``t/2`` inside the outer faces.
"""

from __future__ import annotations

import os

import numpy as np

from midsurf_lib.fea.shell import ShellMesh


def rect_patch(origin, u_vec, v_vec, nu: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """Structured triangulation of a parallelogram ``origin + s u_vec + r v_vec``.

    Cells are split along alternating diagonals (checkerboard), so the mesh has no
    preferred diagonal direction.

    Args:
        origin: corner point [mm].
        u_vec, v_vec: edge vectors [mm].
        nu, nv: number of cells along ``u_vec`` and ``v_vec``.

    Returns:
        ``(nodes, triangles)``.

    Shapes:
        origin, u_vec, v_vec: [3] -> nodes [(nu+1)(nv+1), 3], triangles [2 nu nv, 3].
    """
    o, u, v = (np.asarray(a, dtype=float) for a in (origin, u_vec, v_vec))
    s, r = np.meshgrid(np.linspace(0, 1, nu + 1), np.linspace(0, 1, nv + 1), indexing="ij")
    nodes = o + s.reshape(-1, 1) * u + r.reshape(-1, 1) * v
    idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    flip = ((np.arange(nu)[:, None] + np.arange(nv)[None, :]) % 2).ravel().astype(bool)
    t1 = np.where(flip[:, None], np.stack([a, b, d], 1), np.stack([a, b, c], 1))
    t2 = np.where(flip[:, None], np.stack([b, c, d], 1), np.stack([a, c, d], 1))
    return nodes, np.concatenate([t1, t2])


def merge_patches(patches, thickness_mm: float, join: bool = True, tol: float = 1e-6) -> ShellMesh:
    """Combine triangulated patches into one shell mesh.

    Args:
        patches: iterable of ``(nodes, triangles)``.
        thickness_mm: thickness of every triangle [mm].
        join: merge coincident nodes (connected junctions); False keeps duplicated
            nodes along shared edges, i.e. junctions left open.
        tol: distance below which nodes are coincident [mm].

    Returns:
        The shell mesh.
    """
    nodes, tris, offset = [], [], 0
    for p, t in patches:
        nodes.append(p)
        tris.append(t + offset)
        offset += len(p)
    nodes = np.concatenate(nodes)
    tris = np.concatenate(tris)
    if join:
        keys = np.round(nodes / tol).astype(np.int64)
        _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        nodes = nodes[first]
        tris = inverse.ravel()[tris]
    return ShellMesh(nodes=nodes, triangles=tris, thickness=np.full(len(tris), float(thickness_mm)))


def _cells(length: float, size: float) -> int:
    return max(1, int(np.ceil(length / size - 1e-9)))


def plate_shell(L: float, W: float, t: float, size: float) -> ShellMesh:
    """Mid-plane mesh of the plate ``L x W x t`` with element size about ``size`` [mm]."""
    patch = rect_patch([0, 0, t / 2], [L, 0, 0], [0, W, 0], _cells(L, size), _cells(W, size))
    return merge_patches([patch], t)


def l_bracket_shell(L: float, W: float, H: float, t: float, size: float, join: bool = True) -> ShellMesh:
    """Mid-surface mesh of the L-bracket (see module docstring); ``join=False`` leaves the junction open."""
    h = t / 2
    flange_a = rect_patch([h, 0, h], [L - h, 0, 0], [0, W, 0], _cells(L - h, size), _cells(W, size))
    flange_b = rect_patch([h, 0, h], [0, 0, H - h], [0, W, 0], _cells(H - h, size), _cells(W, size))
    return merge_patches([flange_a, flange_b], t, join=join)


def open_box_shell(A: float, B: float, C: float, t: float, size: float) -> ShellMesh:
    """Mid-surface mesh of the open-top box ``A x B x C`` with wall ``t``."""
    h = t / 2
    a, b, c = A - t, B - t, C - h  # mid-surface spans
    na, nb, nc = _cells(a, size), _cells(b, size), _cells(c, size)
    patches = [
        rect_patch([h, h, h], [a, 0, 0], [0, b, 0], na, nb),  # bottom
        rect_patch([h, h, h], [a, 0, 0], [0, 0, c], na, nc),  # y = t/2 wall
        rect_patch([h, B - h, h], [a, 0, 0], [0, 0, c], na, nc),  # y = B - t/2 wall
        rect_patch([h, h, h], [0, b, 0], [0, 0, c], nb, nc),  # x = t/2 wall
        rect_patch([A - h, h, h], [0, b, 0], [0, 0, c], nb, nc),  # x = A - t/2 wall
    ]
    return merge_patches(patches, t)


def plate_solid(L: float, W: float, t: float):
    """cadquery solid of the plate ``[0, L] x [0, W] x [0, t]``."""
    import cadquery as cq

    return cq.Workplane("XY").box(L, W, t, centered=False).solids().val()


def l_bracket_solid(L: float, W: float, H: float, t: float):
    """cadquery solid of the L-bracket (union of the two flanges)."""
    import cadquery as cq

    a = cq.Workplane("XY").box(L, W, t, centered=False)
    b = cq.Workplane("XY").box(t, W, H, centered=False)
    return a.union(b).solids().val()


def open_box_solid(A: float, B: float, C: float, t: float):
    """cadquery solid of the open-top box (outer ``A x B x C``, wall ``t``)."""
    import cadquery as cq

    return cq.Workplane("XY").box(A, B, C, centered=False).faces(">Z").shell(-t).solids().val()


def write_step(shape, path: str | os.PathLike) -> str:
    """Export a cadquery shape (a solid, or a face for a surface-only file) to STEP.

    Args:
        shape: a ``cadquery.Shape``.
        path: output file.

    Returns:
        The path as a string.
    """
    from cadquery import exporters

    path = os.fspath(path)
    exporters.export(shape, path, exportType="STEP")
    return path
