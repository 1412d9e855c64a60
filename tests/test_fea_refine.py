"""Red-green refinement of shell meshes (midsurf_lib.fea.refine)."""

from __future__ import annotations

import numpy as np
import pytest

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea import ShellMesh
from midsurf_lib.fea.fixtures import merge_patches, plate_shell, rect_patch
from midsurf_lib.fea.refine import edge_keys, refine


def _edge_use(shell: ShellMesh) -> dict[int, int]:
    """How many triangles use each edge, by edge key (node indices of this mesh)."""
    keys, counts = np.unique(edge_keys(shell).ravel(), return_counts=True)
    return dict(zip(keys.tolist(), counts.tolist()))


def _free_length(shell: ShellMesh) -> float:
    keys, counts = np.unique(edge_keys(shell).ravel(), return_counts=True)
    k = keys[counts == 1]
    n = shell.n_nodes
    return float(np.linalg.norm(shell.nodes[k // n] - shell.nodes[k % n], axis=1).sum())


def _normals(shell: ShellMesh) -> np.ndarray:
    v = shell.nodes[shell.triangles]
    return np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_refinement_keeps_the_surface_conforming_and_oriented(seed):
    shell = plate_shell(30.0, 20.0, 2.0, 2.5)
    marked = np.random.default_rng(seed).random(shell.n_triangles) < 0.15
    fine, parent = refine(shell, marked)
    assert fine.n_triangles > shell.n_triangles + 3 * marked.sum() - 1
    np.testing.assert_array_equal(fine.nodes[: shell.n_nodes], shell.nodes)  # old nodes first, unchanged
    # the same area, the same outline (a hanging node would open an inner free edge), no degenerate child
    assert fine.areas_mm2().sum() == pytest.approx(shell.areas_mm2().sum(), rel=1e-12)
    assert _free_length(fine) == pytest.approx(_free_length(shell), rel=1e-12)
    assert max(_edge_use(fine).values()) == 2
    np.testing.assert_allclose(np.bincount(parent, weights=fine.areas_mm2(), minlength=shell.n_triangles),
                               shell.areas_mm2(), rtol=1e-12)  # fmt: skip
    assert np.all(np.einsum("ij,ij->i", _normals(fine), _normals(shell)[parent]) > 0)  # orientation kept
    assert np.all(np.bincount(parent, minlength=shell.n_triangles)[marked] == 4)
    np.testing.assert_array_equal(fine.thickness, shell.thickness[parent])


def test_a_junction_edge_gets_one_midpoint_for_all_its_walls():
    # a plate and a strip standing on it share one row of nodes: splitting the strip's
    # bottom row splits the junction edges, and the plate's triangles on both sides follow
    plate = rect_patch([0, 0, 0], [20.0, 0, 0], [0, 10.0, 0], 10, 5)
    strip = rect_patch([10.0, 0, 0], [0, 10.0, 0], [0, 0, 6.0], 5, 3)
    shell = merge_patches([plate, strip], 1.0)
    before = _edge_use(shell)
    assert max(before.values()) == 3  # the junction edges carry three triangles (the plate's two, the strip's)
    centroids = shell.nodes[shell.triangles].mean(axis=1)
    bottom = (np.abs(centroids[:, 0] - 10.0) < 1e-9) & (centroids[:, 2] < 2.0)
    fine, _ = refine(shell, bottom)
    after = _edge_use(fine)
    assert sum(c == 3 for c in after.values()) == 2 * sum(c == 3 for c in before.values()) == 10  # each split in two
    assert sum(c == 1 for c in after.values()) >= sum(c == 1 for c in before.values())
    assert _free_length(fine) == pytest.approx(_free_length(shell), rel=1e-12)
    assert fine.areas_mm2().sum() == pytest.approx(shell.areas_mm2().sum(), rel=1e-12)


def test_nothing_marked_is_the_same_mesh_and_a_bad_mask_is_refused():
    shell = plate_shell(10.0, 10.0, 1.0, 2.0)
    fine, parent = refine(shell, np.zeros(shell.n_triangles, bool))
    np.testing.assert_array_equal(fine.nodes, shell.nodes)
    np.testing.assert_array_equal(np.sort(parent), np.arange(shell.n_triangles))
    with pytest.raises(MidSurfError, match="mask has shape"):
        refine(shell, np.ones(3, bool))
