"""Attributed face-adjacency topology (paper Sec. 4.2.3): node and edge attributes,
all-pairs shortest-path distances ``D``, all-shortest-route sizes and ``eta_ij``.

Graph: one node per face, one undirected edge per row of ``Model.adj_edges``
(faces sharing at least one B-Rep edge). ``D`` counts hops, with the sentinel ``N``
between connected components and 0 on the diagonal.

Node attributes (:data:`NODE_ATTR_NAMES`, one row per face)
    Adjacency statistics: ``log_degree = log(1 + deg)``, ``degree_frac = deg / max deg``;
    topological-distance statistics within the face's connected component:
    ``mean_dist`` (mean hop distance to the other faces of the component) and
    ``eccentricity`` (largest hop distance), both divided by the component's diameter
    (0 for a single-face component), and ``component_frac`` = component size / N;
    convexity statistics: fractions of incident edges that are ``concave``, ``smooth``,
    ``convex`` (0 for an isolated face); dihedral statistics: mean and max of the
    incident dihedral angles divided by pi; ``self_adjacent`` (seam edge); and the
    surface-type one-hot over :data:`~midsurf_lib.brep.SURFACE_TYPES`. No criterion or
    shape feature enters, as the paper requires of the topology stream.

Edge attributes (both directions of every edge): convexity one-hot
(concave / smooth / convex) and dihedral angle / pi
(:data:`~midsurf_lib.features.bundle.EDGE_ATTR_NAMES`).

Route context
    ``P_ij = {k not in {i, j} : D_ik + D_kj = D_ij}`` is never stored;
    :func:`route_sizes` counts ``|P_ij|`` for every pair in row blocks (``O(N^2)``
    memory, ``O(N^3)`` integer work), and the scorer pools over it with
    :func:`~midsurf_lib.features.bundle.route_mask` chunk by chunk.

``eta_ij`` (:data:`~midsurf_lib.features.bundle.ETA_NAMES`)
    ``graph_distance = D_ij / N`` (1 across components); ``neighbour_overlap`` = Jaccard
    index of the closed neighbourhoods ``N[i] = adj(i) + {i}``; ``route_coverage =
    |P_ij| / N``; ``degree_balance = min(deg_i, deg_j) / max(deg_i, deg_j)`` (1 when
    both are 0). All four lie in ``[0, 1]`` and are symmetric.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix, identity
from scipy.sparse.csgraph import connected_components, shortest_path

from midsurf_lib.brep import SURFACE_TYPES

__all__ = [
    "NODE_ATTR_NAMES",
    "adjacency_matrix",
    "hop_distances",
    "node_attributes",
    "edge_features",
    "route_sizes",
    "eta_features",
]

NODE_ATTR_NAMES = (
    "log_degree",
    "degree_frac",
    "mean_dist",
    "eccentricity",
    "component_frac",
    "concave_frac",
    "smooth_frac",
    "convex_frac",
    "dihedral_mean",
    "dihedral_max",
    "self_adjacent",
) + tuple(f"type_{name}" for name in SURFACE_TYPES)


def adjacency_matrix(n: int, adj_edges: np.ndarray) -> csr_matrix:
    """Symmetric 0/1 adjacency ``[N, N]`` (sparse) of the face-adjacency graph."""
    e = np.asarray(adj_edges, dtype=np.int64).reshape(-1, 2)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    a = coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n)).tocsr()
    a.data[:] = 1
    return a


def hop_distances(n: int, adj_edges: np.ndarray) -> np.ndarray:
    """All-pairs hop distances, sentinel ``N`` across components.

    Shapes
    ------
    -> int32 [N, N]
    """
    if n == 0:
        return np.zeros((0, 0), dtype=np.int32)
    d = shortest_path(adjacency_matrix(n, adj_edges), method="D", directed=False, unweighted=True)
    d[~np.isfinite(d)] = n
    return d.astype(np.int32)


def node_attributes(model, dist: np.ndarray) -> np.ndarray:
    """Node attribute matrix, columns :data:`NODE_ATTR_NAMES`.

    Shapes
    ------
    -> float32 [N, len(NODE_ATTR_NAMES)]
    """
    n = model.n_faces
    e = model.adj_edges.reshape(-1, 2)
    deg = np.bincount(e.ravel(), minlength=n).astype(float)
    _, comp = connected_components(adjacency_matrix(n, e), directed=False)
    same = comp[:, None] == comp[None, :]
    comp_size = np.bincount(comp)[comp].astype(float)
    dfin = np.where(same, dist, 0).astype(float)
    ecc = dfin.max(1)
    diam = np.zeros(comp.max() + 1)
    np.maximum.at(diam, comp, ecc)
    diam_f = np.maximum(diam[comp], 1.0)
    mean_dist = dfin.sum(1) / np.maximum(comp_size - 1, 1) / diam_f

    conv = np.zeros((n, 3))
    dih_sum = np.zeros(n)
    dih_max = np.zeros(n)
    if len(e):
        col = model.adj_convexity + 1
        for end in (0, 1):
            np.add.at(conv, (e[:, end], col), 1.0)
            np.add.at(dih_sum, e[:, end], model.adj_dihedral)
            np.maximum.at(dih_max, e[:, end], model.adj_dihedral)
    conv_frac = conv / np.maximum(deg, 1)[:, None]
    onehot = np.zeros((n, len(SURFACE_TYPES)))
    onehot[np.arange(n), np.clip(model.surface_type, 0, len(SURFACE_TYPES) - 1)] = 1.0
    cols = [
        np.log1p(deg),
        deg / max(deg.max(initial=0.0), 1.0),
        mean_dist,
        ecc / diam_f,
        comp_size / n,
        conv_frac[:, 0],
        conv_frac[:, 1],
        conv_frac[:, 2],
        dih_sum / np.maximum(deg, 1) / np.pi,
        dih_max / np.pi,
        model.self_adjacent.astype(float),
    ]
    return np.column_stack(cols + [onehot]).astype(np.float32)


def edge_features(model) -> tuple[np.ndarray, np.ndarray]:
    """Both directions of every adjacency edge and their attributes.

    Shapes
    ------
    -> edge_index int64 [2, 2E], edge_attr float32 [2E, 4]
    """
    e = model.adj_edges.reshape(-1, 2).astype(np.int64)
    index = np.concatenate([e, e[:, ::-1]], axis=0).T.copy()
    attr = np.zeros((len(e), 4))
    attr[np.arange(len(e)), model.adj_convexity + 1] = 1.0
    attr[:, 3] = model.adj_dihedral / np.pi
    return index, np.concatenate([attr, attr], axis=0).astype(np.float32)


def route_sizes(dist: np.ndarray) -> np.ndarray:
    """``|P_ij|`` for every ordered pair, without ``N^3`` memory.

    Row ``i`` is computed as ``sum_k [D_ik + D_kj == D_ij] - 2`` (the endpoints always
    satisfy the equation), which is 0 for adjacent and cross-component pairs.

    Shapes
    ------
    dist int [N, N] -> int32 [N, N] (symmetric, zero diagonal)
    """
    n = dist.shape[0]
    dt = np.int16 if 2 * n < np.iinfo(np.int16).max else np.int32
    d = dist.astype(dt)
    out = np.zeros((n, n), dtype=np.int32)
    for i in range(n - 1):
        rest = d[:, i + 1 :]
        hits = (d[i][:, None] + rest) == d[i, i + 1 :][None, :]
        out[i, i + 1 :] = np.count_nonzero(hits, axis=0) - 2
    out = out + out.T
    return out


def eta_features(dist: np.ndarray, adj_edges: np.ndarray, routes: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """``eta_ij`` for the given pairs (module docstring).

    Shapes
    ------
    dist [N, N], adj_edges [E, 2], routes [N, N], pairs [P, 2] -> float [P, 4]
    """
    n = dist.shape[0]
    i, j = pairs[:, 0], pairs[:, 1]
    a = adjacency_matrix(n, adj_edges)
    deg = np.asarray(a.sum(1)).ravel().astype(float)
    closed = (a + identity(n, dtype=np.int8, format="csr")).astype(np.int32)
    common = (closed @ closed).toarray()[i, j].astype(float)
    union = (deg[i] + 1) + (deg[j] + 1) - common
    lo, hi = np.minimum(deg[i], deg[j]), np.maximum(deg[i], deg[j])
    return np.stack(
        [
            dist[i, j] / max(n, 1),
            common / np.maximum(union, 1.0),
            routes[i, j] / max(n, 1),
            np.where(hi > 0, lo / np.where(hi > 0, hi, 1.0), 1.0),
        ],
        axis=1,
    )
