"""Junctions: extension to neighbouring mid-surfaces, welding, stitching, bridging, gaps.

Steps 4-5 of the algorithm in :mod:`midsurf_lib.midsurface`. Everything here works on
plain arrays: ``nodes [n, 3]``, ``tris [m, 3]`` and ``tri_piece [m]`` (the piece each
triangle comes from).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from midsurf_lib.midsurface.result import Gap


def _node_graph(tris: np.ndarray, n: int):
    r = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    c = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    return coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n))


def _components(tris: np.ndarray, n: int) -> np.ndarray:
    """Connected-component label of each triangle (through shared nodes)."""
    _, lab = connected_components(_node_graph(tris, n), directed=False)
    return lab[tris[:, 0]]


def _boundary_edges(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges used by exactly one triangle ``[b, 2]`` (as wound) and that triangle's index."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    owner = np.tile(np.arange(len(tris)), 3)
    lo, hi = e.min(axis=1), e.max(axis=1)
    key = lo * (int(e.max(initial=0)) + 1) + hi
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    sel = cnt[inv.reshape(-1)] == 1
    return e[sel], owner[sel]


def _first_unique_rows(a: np.ndarray) -> np.ndarray:
    """Sorted indices of the first occurrence of each distinct row of an int array."""
    if len(a) == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(a.T[::-1])
    sa = a[order]
    new = np.ones(len(a), dtype=bool)
    new[1:] = np.any(sa[1:] != sa[:-1], axis=1)
    # first occurrence in the original order within each run of equal rows
    run = np.cumsum(new) - 1
    first = np.full(run[-1] + 1, len(a))
    np.minimum.at(first, run, order)
    return np.sort(first)


def _junction_candidates(model, groups, pieces) -> set:
    """Pairs of pieces whose solid faces are adjacent (directly or via a lateral face)."""
    grouped = {f for a, b in groups for f in (*a, *b)}
    nbr: dict[int, set] = defaultdict(set)
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        nbr[int(i)].add(int(j))
        nbr[int(j)].add(int(i))
    reach: list[set] = []
    for pc in pieces:
        r = set(pc.faces)
        for f in pc.faces:
            r |= nbr[f]
            for g in nbr[f]:
                if g not in grouped:  # through a lateral face
                    r |= nbr[g]
        reach.append(r)
    n = len(pieces)
    direct = np.zeros((n, n), dtype=bool)
    lateral = np.zeros((n, n), dtype=bool)
    for i in range(n):
        near = set(pieces[i].faces)
        for f in pieces[i].faces:
            near |= nbr[f]
        for j in range(n):
            if j != i and near & pieces[j].faces:
                direct[i, j] = True
            elif j != i and reach[i] & pieces[j].faces:
                lateral[i, j] = True
    # through a lateral face only when no third piece already links the two directly
    two_step = (direct.astype(int) @ direct.astype(int)) > 0
    pair = direct | (lateral & ~two_step)
    return {(i, j) for i in range(n) for j in range(i + 1, n) if pair[i, j] or pair[j, i]}


def _edge_directions(nodes, tris, be, owner):
    """Outward in-surface unit direction of each boundary edge and its midpoint."""
    a, b = nodes[be[:, 0]], nodes[be[:, 1]]
    t = tris[owner]
    third = np.where(
        (t[:, 0] != be[:, 0]) & (t[:, 0] != be[:, 1]), t[:, 0], np.where((t[:, 1] != be[:, 0]) & (t[:, 1] != be[:, 1]), t[:, 1], t[:, 2])
    )
    c = nodes[third]
    nt = np.cross(nodes[t[:, 1]] - nodes[t[:, 0]], nodes[t[:, 2]] - nodes[t[:, 0]])
    d = np.cross(b - a, nt)
    d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
    m = 0.5 * (a + b)
    flip = np.einsum("ij,ij->i", d, m - c) < 0
    d[flip] = -d[flip]
    return d, m


#: Largest pull-back of an overshooting boundary, in thicknesses. A patch can overshoot
#: the neighbouring mid-surface by at most half a wall; a larger backward move would be
#: a bend's far tangent line mistaken for an overshoot.
_PULL_BACK = 0.5


def _extend(nodes, normals, tris, tri_piece, node_piece, piece_t, pairs, config, h, rays=None):
    """Move boundary nodes of each piece onto the neighbouring pieces' surfaces.

    With ``rays`` (the solid's :class:`~midsurf_lib.midsurface.patch._Rays`), a move whose
    path leaves the solid (at a quarter, half or three quarters of the way, by more than
    ``weld_tol * t``) is not made: the neighbour's plane is reached through empty space
    (a ring's edge at a notch facing a plate's mid-plane across the slot), and such an
    extension covers a notch with wall.
    """
    nodes = nodes.copy()
    if not pairs:
        return nodes
    partners: dict[int, set] = defaultdict(set)
    for i, j in pairs:
        partners[i].add(j)
        partners[j].add(i)
    be, owner = _boundary_edges(tris)
    d, m = _edge_directions(nodes, tris, be, owner)
    # planes of a neighbour are taken at its boundary nodes: a tangent neighbour (a bend
    # after a flange) is parallel there and is left to welding
    trees = {}
    bpiece = tri_piece[owner]
    for p in partners:
        idx = np.unique(be[bpiece == p])
        if len(idx):
            trees[p] = (cKDTree(nodes[idx]), idx)
    weld = config.weld_tol * float(np.min(piece_t))
    sin_min = math.sin(math.radians(config.min_join_angle_deg))
    # per boundary edge: the plane (piece, point, normal) it extends to, found for all
    # edges of a piece against one neighbour at a time; the nearest plane wins
    node_planes: dict[int, list] = defaultdict(list)
    for p in np.unique(bpiece):
        edges = np.flatnonzero(bpiece == p)
        best_s = np.full(len(edges), np.inf)
        best_q = np.full(len(edges), -1)
        best_pt = np.zeros((len(edges), 3))
        best_n = np.zeros((len(edges), 3))
        me, de = m[edges], d[edges]
        for q in partners.get(int(p), ()):
            if q not in trees:
                continue
            reach = config.join_reach * max(piece_t[p], piece_t[q])
            back = _PULL_BACK * max(piece_t[p], piece_t[q])
            tree, idx = trees[q]
            dist, j = tree.query(me)
            ok = (dist <= reach + h) & (dist > weld)
            if not ok.any():
                continue
            qpt, qn = nodes[idx[j]], normals[idx[j]]
            sv = np.full(len(edges), np.inf)
            for _ in range(2):  # re-linearise at the landing point once (curved neighbours)
                den = np.einsum("ij,ij->i", de, qn)
                ok &= np.abs(den) >= sin_min
                with np.errstate(divide="ignore", invalid="ignore"):
                    sv = np.where(ok, np.einsum("ij,ij->i", qpt - me, qn) / den, np.inf)
                ok &= (sv <= reach) & (sv >= -back)
                land = me + np.where(ok, sv, 0.0)[:, None] * de
                dist2, j2 = tree.query(land)
                ok &= dist2 <= reach + h
                qpt, qn = nodes[idx[j2]], normals[idx[j2]]
            better = ok & (np.abs(sv) < np.abs(best_s))
            best_s[better] = sv[better]
            best_q[better] = q
            best_pt[better] = qpt[better]
            best_n[better] = qn[better]
        for k in np.flatnonzero(best_q >= 0):
            e = edges[k]
            for v in be[e]:
                node_planes[int(v)].append((int(best_q[k]), best_pt[k], best_n[k], d[e]))
    moved = nodes.copy()
    for v, planes in node_planes.items():
        # one plane per neighbouring piece and direction (merge near-parallel planes)
        uniq = []
        for q, qpt, qn, de in planes:
            for u in uniq:
                if abs(float(u[2] @ qn)) > math.cos(math.radians(10)):
                    u[3].append(de)
                    break
            else:
                uniq.append([q, qpt, qn, [de]])
        b = nodes[v]
        p = int(node_piece[v])
        reach = config.join_reach * max([piece_t[p]] + [piece_t[u[0]] for u in uniq])
        back = _PULL_BACK * max([piece_t[p]] + [piece_t[u[0]] for u in uniq])
        target = None
        if len(uniq) >= 2:
            nb = normals[v]
            A = np.vstack([nb] + [u[2] for u in uniq])
            rhs = np.array([nb @ b] + [u[2] @ u[1] for u in uniq])
            sol, _, rank, sv = np.linalg.lstsq(A, rhs, rcond=None)
            if rank == 3 and sv[-1] > 0.2 and np.linalg.norm(sol - b) <= math.sqrt(2) * reach + 1e-12:
                target = sol
        if target is None:
            best = None
            for q, qpt, qn, des in uniq:
                dd = np.sum(des, axis=0)
                dd /= max(np.linalg.norm(dd), 1e-300)
                den = float(dd @ qn)
                if abs(den) < sin_min:
                    continue
                s = float((qpt - b) @ qn) / den
                if -back <= s <= reach and (best is None or abs(s) < abs(best)):
                    best = s
                    target = b + s * dd
        if target is not None:
            moved[v] = target
    if rays is not None:
        v = np.flatnonzero(np.any(moved != nodes, axis=1))
        if len(v):
            path = np.stack([nodes[v] + f * (moved[v] - nodes[v]) for f in (0.25, 0.5, 0.75)], axis=1)
            tol = config.weld_tol * float(np.min(piece_t))
            ok = rays.inside(path.reshape(-1, 3), tol).reshape(len(v), 3).all(axis=1)
            moved[v[~ok]] = nodes[v[~ok]]
    return moved


def _weld_and_stitch(nodes, tris, tri_piece, thick, tol):
    """Merge nodes within ``tol``; insert boundary nodes into other pieces' boundary edges."""
    for _ in range(3):
        nodes, tris, tri_piece, thick = _weld(nodes, tris, tri_piece, thick, tol)
        nodes, tris, tri_piece, thick, n_split = _stitch(nodes, tris, tri_piece, thick, tol)
        if n_split == 0:
            break
    nodes, tris, tri_piece, thick = _weld(nodes, tris, tri_piece, thick, tol)
    return nodes, tris, tri_piece, thick


def _weld(nodes, tris, tri_piece, thick, tol):
    pairs = cKDTree(nodes).query_pairs(tol, output_type="ndarray")
    if len(pairs):
        g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(nodes), len(nodes)))
        _, lab = connected_components(g, directed=False)
        cnt = np.bincount(lab)
        centre = np.zeros((lab.max() + 1, 3))
        np.add.at(centre, lab, nodes)
        centre /= cnt[:, None]
        multi = cnt[lab] > 1
        nodes = np.where(multi[:, None], centre[lab], nodes)
        # representative: first node of each cluster
        _, first = np.unique(lab, return_index=True)
        tris = first[lab][tris]
    return _clean(nodes, tris, tri_piece, thick)


def _clean(nodes, tris, tri_piece, thick):
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])
    p = nodes
    a2 = np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]], p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
    scale = float(np.ptp(nodes, axis=0).max()) if len(nodes) else 1.0
    ok &= a2 > 1e-10 * scale**2
    tris, tri_piece, thick = tris[ok], tri_piece[ok], thick[ok]
    # identical triangles from overlapping pieces: keep one
    first = _first_unique_rows(np.sort(tris, axis=1))
    return nodes, tris[first], tri_piece[first], thick[first]


def _stitch(nodes, tris, tri_piece, thick, tol):
    be, owner = _boundary_edges(tris)
    if len(be) == 0:
        return nodes, tris, tri_piece, thick, 0
    bnodes = np.unique(be)
    node_pieces: dict[int, set] = defaultdict(set)
    for (a, b), o in zip(be, owner):
        node_pieces[int(a)].add(int(tri_piece[o]))
        node_pieces[int(b)].add(int(tri_piece[o]))
    tree = cKDTree(nodes[bnodes])
    a, b = nodes[be[:, 0]], nodes[be[:, 1]]
    mid = 0.5 * (a + b)
    half = 0.5 * np.linalg.norm(b - a, axis=1)
    splits: dict[int, list] = defaultdict(list)
    for e in range(len(be)):
        cand = tree.query_ball_point(mid[e], half[e] + tol)
        if not cand:
            continue
        pe = int(tri_piece[owner[e]])
        ab = b[e] - a[e]
        L2 = float(ab @ ab)
        if L2 <= 0:
            continue
        for ci in cand:
            v = int(bnodes[ci])
            if v == be[e, 0] or v == be[e, 1] or pe in node_pieces[v]:
                continue
            s = float((nodes[v] - a[e]) @ ab) / L2
            if s <= 1e-6 or s >= 1 - 1e-6:
                continue
            if np.linalg.norm(a[e] + s * ab - nodes[v]) > tol:
                continue
            if np.linalg.norm(nodes[v] - a[e]) <= tol or np.linalg.norm(nodes[v] - b[e]) <= tol:
                continue
            splits[e].append((s, v))
    if not splits:
        return nodes, tris, tri_piece, thick, 0
    by_tri: dict[int, list] = defaultdict(list)
    for e, lst in splits.items():
        by_tri[int(owner[e])].append(e)
    new_t, new_p, new_th = [], [], []
    drop = np.zeros(len(tris), bool)
    for t_idx, edges in by_tri.items():
        # split one edge per triangle per pass (others are handled in the next pass)
        e = edges[0]
        va, vb = int(be[e, 0]), int(be[e, 1])
        tri = tris[t_idx]
        vc = int([x for x in tri if x != va and x != vb][0])
        chain = [va] + [v for _, v in sorted(splits[e])] + [vb]
        # keep the winding of the original triangle (va -> vb is its wound edge order)
        for u, w in zip(chain[:-1], chain[1:]):
            new_t.append((u, w, vc))
            new_p.append(tri_piece[t_idx])
            new_th.append(thick[t_idx])
        drop[t_idx] = True
    tris = np.concatenate([tris[~drop], np.array(new_t, dtype=np.int64).reshape(-1, 3)])
    tri_piece = np.concatenate([tri_piece[~drop], np.array(new_p, dtype=tri_piece.dtype)])
    thick = np.concatenate([thick[~drop], np.array(new_th, dtype=float)])
    return nodes, tris, tri_piece, thick, len(by_tri)


def _bridge(nodes, tris, tri_piece, thick, pieces, piece_t, pairs, config, rays=None):
    """Close junctions between parallel, offset pieces with a strip of triangles.

    Walls that continue with an offset (a joggle, a stepped plate made of separate
    walls) have parallel mid-surfaces that no extension can reach. When two junction
    pieces still share no node, the parts of their boundaries that face each other
    (nodes within ``1.25 * d + weld_tol * t`` of the other boundary, ``d`` the smallest
    distance, and ``d <= join_reach * t``) are zipped into a ruled strip. The strip's
    elements carry the smaller of the two thicknesses. With ``rays`` (the solid's
    :class:`~midsurf_lib.midsurface.patch._Rays`), strip triangles that leave the solid
    at any of their sample points (by more than the weld tolerance, ``weld_tol * t``;
    :func:`_inside_solid`) are dropped: a strip across empty space joins walls that the
    solid does not join (a pad facing a skin across a pocket) and stiffens the shell.
    """
    if not pairs:
        return tris, tri_piece, thick
    new_t, new_p, new_th = [], [], []
    be, owner = _boundary_edges(tris)
    ep = tri_piece[owner]
    piece_nodes = [set(np.unique(tris[tri_piece == p]).tolist()) for p in range(len(pieces))]
    for i, j in sorted(pairs):
        if piece_nodes[i] & piece_nodes[j]:
            continue
        ei, ej = be[ep == i], be[ep == j]
        if len(ei) == 0 or len(ej) == 0:
            continue
        t = float(min(piece_t[i], piece_t[j]))
        d = min(_boundary_distance(nodes, ei, ej), _boundary_distance(nodes, ej, ei))
        if not (d <= config.join_reach * max(piece_t[i], piece_t[j])):
            continue
        lim = 1.25 * d + config.weld_tol * t
        ci = _facing_chain(nodes, ei, ej, lim)
        cj = _facing_chain(nodes, ej, ei, lim)
        if ci is None or cj is None:
            continue
        strip = _zip_chains(nodes, ci, cj)
        if strip and rays is not None:
            inside = _inside_solid(rays, nodes[np.array(strip)], config.weld_tol * t)
            strip = [tri for tri, ok in zip(strip, inside) if ok]
        if not strip:
            continue
        new_t += strip
        new_p += [i] * len(strip)
        new_th += [t] * len(strip)
        # piece_nodes keeps the nodes each piece had before bridging: a strip from i to a
        # third piece that already shares a corner node with j must not count as joining
        # i and j (it used to, and left long junctions open, e.g. a floor and its flange)
    if not new_t:
        return tris, tri_piece, thick
    tris = np.concatenate([tris, np.array(new_t, dtype=np.int64)])
    tri_piece = np.concatenate([tri_piece, np.array(new_p, dtype=tri_piece.dtype)])
    thick = np.concatenate([thick, np.array(new_th, dtype=float)])
    _, tris, tri_piece, thick = _clean(nodes, tris, tri_piece, thick)
    return tris, tri_piece, thick


#: Barycentric sample points of the inside test of a bridge triangle: the centroid, and
#: the points between it and each corner and each edge midpoint (a strip from a pad to a
#: skin across a pocket has its centroid in the pad; the points nearer the skin are in air).
_BRIDGE_SAMPLES = np.array([[2, 2, 2], [4, 1, 1], [1, 4, 1], [1, 1, 4], [2.5, 2.5, 1], [1, 2.5, 2.5], [2.5, 1, 2.5]]) / 6.0


def _inside_solid(rays, corners: np.ndarray, tol: float) -> np.ndarray:
    """Which triangles lie inside the solid (or within ``tol`` of its surface, for a strip
    that runs along a face) at all of their sample points.

    Shapes:
        corners: [m, 3, 3] -> [m] bool.
    """
    pts = np.einsum("si,mik->msk", _BRIDGE_SAMPLES, corners).reshape(-1, 3)
    return rays.inside(pts, tol).reshape(len(corners), len(_BRIDGE_SAMPLES)).all(axis=1)


def _facing_chain(nodes, e1, e2, lim):
    """Longest chain of boundary edges ``e1`` whose two nodes lie within ``lim`` of ``e2``."""
    verts = np.unique(e1)
    close = _point_segment_distances(nodes[verts], nodes, e2) <= lim
    near = dict(zip(verts.tolist(), close.tolist()))
    sel = [tuple(map(int, e)) for e in e1 if near[int(e[0])] and near[int(e[1])]]
    if not sel:
        return None
    nbr: dict[int, list] = defaultdict(list)
    for a, b in sel:
        nbr[a].append(b)
        nbr[b].append(a)
    seen, best = set(), None
    for start in nbr:
        if start in seen:
            continue
        # walk a component; start from an end (degree 1) when there is one
        comp, stack = [], [start]
        while stack:
            v = stack.pop()
            if v in seen:
                continue
            seen.add(v)
            comp.append(v)
            stack += nbr[v]
        ends = [v for v in comp if len(nbr[v]) == 1]
        v = ends[0] if ends else comp[0]
        chain, prev = [v], None
        while True:
            nxt = [w for w in nbr[v] if w != prev and w not in chain]
            if not nxt:
                break
            prev, v = v, nxt[0]
            chain.append(v)
        if len(chain) >= 2 and (best is None or len(chain) > len(best)):
            best = chain
    return best


def _zip_chains(nodes, ci, cj):
    """Triangles of a ruled strip between two polylines (advancing-front zipper).

    Chain ``j`` is projected onto chain ``i`` (arc length); where the projection runs
    backwards (a boundary walk that doubles back over a few edges) chain ``j`` is cut
    there, and each forward run is zipped to the part of chain ``i`` it projects onto,
    so a local zigzag leaves a short opening instead of the whole junction open.
    """
    pi, pj = nodes[ci], nodes[cj]
    # arc-length parameter of chain i; chain j projected onto it
    seg = np.linalg.norm(np.diff(pi, axis=0), axis=1)
    si = np.concatenate([[0.0], np.cumsum(seg)])
    sj = np.empty(len(cj))
    for k, x in enumerate(pj):
        a, b = pi[:-1], pi[1:]
        ab = b - a
        u = np.clip(np.einsum("ij,ij->i", x - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        dist = np.linalg.norm(a + u[:, None] * ab - x, axis=1)
        m = int(np.argmin(dist))
        sj[k] = si[m] + u[m] * seg[m]
    cj = np.asarray(cj)
    if sj[0] > sj[-1]:
        cj, sj = cj[::-1], sj[::-1]
    cuts = np.flatnonzero(np.diff(sj) < -1e-9) + 1
    if len(cuts) == 0:
        return _zip_run(ci, si, cj, sj)
    out = []
    ci = np.asarray(ci)
    for run in np.split(np.arange(len(cj)), cuts):
        if len(run) < 2 or sj[run[-1]] - sj[run[0]] <= 1e-9:
            continue
        lo, hi = sj[run[0]], sj[run[-1]]
        # the nodes of chain i under this run, and one more on either side
        k0 = max(int(np.searchsorted(si, lo, side="right")) - 1, 0)
        k1 = min(int(np.searchsorted(si, hi, side="left")), len(ci) - 1)
        if k1 <= k0:
            continue
        out += _zip_run(ci[k0 : k1 + 1], si[k0 : k1 + 1], cj[run], sj[run])
    return out


def _zip_run(ci, si, cj, sj):
    """The zipper over one pair of chains whose arc-length parameters both increase."""
    out = []
    a, b = 0, 0
    while a < len(ci) - 1 or b < len(cj) - 1:
        adv_i = b == len(cj) - 1 or (a < len(ci) - 1 and si[a + 1] <= sj[b + 1])
        if adv_i:
            out.append((int(ci[a]), int(ci[a + 1]), int(cj[b])))
            a += 1
        else:
            out.append((int(ci[a]), int(cj[b + 1]), int(cj[b])))
            b += 1
    return out


def _junction_gaps(nodes, tris, tri_piece, pieces, piece_t, pairs, config, h):
    """Smallest boundary-to-boundary distance of each junction (0 when nodes are shared)."""
    out = []
    if not pairs:
        return out
    be, owner = _boundary_edges(tris)
    ep = tri_piece[owner]
    piece_nodes = {}
    for p in range(len(pieces)):
        piece_nodes[p] = set(np.unique(tris[tri_piece == p]).tolist())
    for i, j in sorted(pairs):
        t = float(max(piece_t[i], piece_t[j]))
        window = config.gap_window * t + h
        connected = bool(piece_nodes[i] & piece_nodes[j])
        if connected:
            gap = 0.0
        else:
            gap = min(_boundary_distance(nodes, be[ep == i], be[ep == j]), _boundary_distance(nodes, be[ep == j], be[ep == i]))
        if gap > window:  # not close in space: no junction between these pieces
            continue
        out.append(Gap(pieces[i].group, pieces[j].group, float(gap), t, connected))
    return out


def _boundary_distance(nodes, e1, e2) -> float:
    """Smallest distance from the nodes of edges ``e1`` to the segments ``e2``."""
    if len(e1) == 0 or len(e2) == 0:
        return math.inf
    return float(_point_segment_distances(nodes[np.unique(e1)], nodes, e2).min())


def _point_segment_distances(pts, nodes, segs, k: int = 8) -> np.ndarray:
    """Distance of each point to the nearest of the segments ``segs`` (node index pairs),
    searched among the ``k`` segments with the nearest midpoints."""
    if len(segs) == 0:
        return np.full(len(pts), np.inf)
    a, b = nodes[segs[:, 0]], nodes[segs[:, 1]]
    tree = cKDTree(0.5 * (a + b))
    k = min(k, len(segs))
    _, idx = tree.query(pts, k=k)
    idx = np.asarray(idx).reshape(len(pts), -1)
    best = np.full(len(pts), np.inf)
    for c in range(idx.shape[1]):
        aa, bb = a[idx[:, c]], b[idx[:, c]]
        ab = bb - aa
        u = np.clip(np.einsum("ij,ij->i", pts - aa, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        best = np.minimum(best, np.linalg.norm(aa + u[:, None] * ab - pts, axis=1))
    return best
