"""The shell quality model that ``best``, ``midsurface`` and ``modal`` share.

One rule decides whether a shell is a model of its solid (:func:`shell_verdict`): the
solid is one body, so its shell must be one connected piece; a shell in several pieces
is refused by ``modal`` and reported so by ``midsurface``, with the same words. Beside
it, warnings that do not refuse the shell:

- ``t * A`` of the shell against the solid volume outside :data:`VOLUME_BAND`
  (walls left out, or walls counted twice);
- cracks inside a wall (:func:`wall_cracks`): mesh boundary edges past which the wall's
  own material goes on between two grouped faces, so the shell has a slit or a hole
  where the solid has a wall;
- groups held by one or two nodes (``weak_groups`` of the report).

:func:`cheap_checks` gives the label-free checks that need no shell (coverage of the
solid's volume by ``t * A`` of the groups' opposed faces, from rays, connectivity of the groups' face
graph, thickness classes): ``best`` ranks its candidates by them before it builds any.
"""

from __future__ import annotations

import math

import numpy as np

from midsurf_lib.features.raycast import first_hits

__all__ = ["VOLUME_BAND", "CRACK_MIN_LENGTH", "wall_sets", "wall_cracks", "volume_warning", "shell_verdict", "cheap_checks"]

#: ``t * A_shell / V_solid`` outside this band is warned about: below, walls are missing
#: from the shell (the lateral material a shell never models, fillets and bosses, is a
#: few per cent on the real parts of ``../shared/realdata``); above, walls overlap.
VOLUME_BAND = (0.85, 1.15)
#: A run of crack edges shorter than this many thicknesses is not reported (a corner
#: of a weld, not a slit).
CRACK_MIN_LENGTH = 3.0


def _boundary_edges(tris: np.ndarray):
    """Boundary edges ``[e, 2]`` of a triangle mesh, the triangle owning each, its third node."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    third = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    owner = np.tile(np.arange(len(tris)), 3)
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    b = cnt[inv.reshape(-1)] == 1
    return e[b], owner[b], third[b]


def wall_cracks(model, shell, min_length_t: float = CRACK_MIN_LENGTH) -> list:
    """Cracks inside a wall: runs of shell boundary edges that lie inside grouped faces.

    For every boundary edge of the mesh, a point half a thickness past the edge (in the
    triangle's plane, away from it) is probed with two rays along the triangle's normal:
    when both meet a face of a group (either side of any group) and the two distances add
    up to between half and three times the local thickness, the wall goes on past the
    edge, so the edge is a slit or a hole in the shell and not an edge of the part (at a
    free edge or a hole the rays meet a lateral face or nothing; at a T-junction they run
    along the other wall). Flagged edges sharing nodes form one run; runs at least
    ``min_length_t`` thicknesses long are returned, longest first.

    Returns
    -------
    list of dict
        ``group`` (of the longest edge's triangle), ``groups`` (all groups along the run),
        ``length_mm``, ``length_t``, ``n_edges``, ``location_mm`` (the run's midpoint).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    nodes, tris = np.asarray(shell.nodes, float), np.asarray(shell.triangles)
    if len(tris) == 0:
        return []
    edges, owner, third = _boundary_edges(tris)
    if len(edges) == 0:
        return []
    p0, p1, p2 = nodes[edges[:, 0]], nodes[edges[:, 1]], nodes[third]
    tri_n = np.cross(nodes[tris[owner, 1]] - nodes[tris[owner, 0]], nodes[tris[owner, 2]] - nodes[tris[owner, 0]])
    tri_n /= np.maximum(np.linalg.norm(tri_n, axis=1), 1e-300)[:, None]
    u = p1 - p0
    length = np.linalg.norm(u, axis=1)
    u /= np.maximum(length, 1e-300)[:, None]
    out = np.cross(u, tri_n)
    mid = 0.5 * (p0 + p1)
    out *= np.where(np.einsum("ij,ij->i", out, p2 - mid) > 0, -1.0, 1.0)[:, None]
    t = np.asarray(shell.thickness, float)[owner]
    q = mid + 0.5 * t[:, None] * out
    grouped = np.zeros(model.n_faces, bool)
    for a, b in shell.groups:
        grouped[list(a) + list(b)] = True
    v, f, fid = np.asarray(model.tri_vertices, float), np.asarray(model.tri_faces), np.asarray(model.tri_face_id)
    hit, dist = first_hits(v, f, np.concatenate([q, q]), np.concatenate([tri_n, -tri_n]))  # one cast, both ways
    hit_a, hit_b, da, db = hit[: len(q)], hit[len(q) :], dist[: len(q)], dist[len(q) :]
    ok = (hit_a >= 0) & (hit_b >= 0)
    on_groups = np.zeros(len(q), bool)
    on_groups[ok] = grouped[fid[hit_a[ok]]] & grouped[fid[hit_b[ok]]]
    span = np.where(ok, da + db, np.inf)
    crack = on_groups & (span >= 0.5 * t) & (span <= 3.0 * t)
    if not crack.any():
        return []
    ce = edges[crack]
    n = len(nodes)
    _, lab = connected_components(coo_matrix((np.ones(len(ce)), (ce[:, 0], ce[:, 1])), shape=(n, n)), directed=False)
    run = lab[ce[:, 0]]
    gid = np.asarray(shell.group_id)[owner[crack]]
    runs = []
    for r in np.unique(run):
        sel = run == r
        ln = float(length[crack][sel].sum())
        tr = float(np.median(t[crack][sel]))
        if ln < min_length_t * tr:
            continue
        m = mid[crack][sel]
        k = int(np.argmin(np.linalg.norm(m - m.mean(axis=0), axis=1)))
        runs.append({"group": int(gid[sel][np.argmax(length[crack][sel])]),
                     "groups": sorted({int(g) for g in gid[sel]}), "length_mm": round(ln, 3),
                     "length_t": round(ln / tr, 2), "n_edges": int(sel.sum()),
                     "location_mm": [round(float(x), 3) for x in m[k]]})  # fmt: skip
    return sorted(runs, key=lambda c: -c["length_mm"])


def volume_warning(ratio, band=VOLUME_BAND) -> str:
    """The warning for a ``t * A / V`` ratio outside ``band`` (empty when inside).

    >>> volume_warning(0.625)
    't*A/V 0.625 is below 0.85: walls of the solid are missing from the shell'
    >>> volume_warning(0.97)
    ''
    """
    if ratio is None or not math.isfinite(ratio):
        return "t*A/V unknown (no solid volume)"
    if ratio < band[0]:
        return f"t*A/V {ratio:.3f} is below {band[0]:g}: walls of the solid are missing from the shell"
    if ratio > band[1]:
        return f"t*A/V {ratio:.3f} is above {band[1]:g}: walls overlap or are counted twice"
    return ""


def shell_verdict(rep: dict) -> dict:
    """The verdict on a :func:`~midsurf_lib.shellcheck.report.shell_report`, the same in
    ``midsurface`` and ``modal``.

    Returns
    -------
    dict
        ``solvable`` (one connected piece: ``modal`` solves it), ``status`` (one line:
        connected, or why not), ``warnings`` (t*A/V outside the band, cracks inside a
        wall, weakly attached groups; they do not refuse the shell).
    """
    nc, ns = rep["n_components"], rep["n_wall_sets"]
    if nc == 1:
        status = "connected"
    elif rep["connected_as_walls"]:
        status = (f"NOT ONE PIECE: {nc} pieces, one per wall set: the walls that join them in the solid are not in "
                  "the groups (`midsurf modal` refuses this shell)")  # fmt: skip
    else:
        status = f"NOT CONNECTED: {nc} pieces for {ns} wall set(s) (`midsurf modal` refuses this shell)"
    warn = []
    vw = volume_warning(rep.get("volume_ratio"))
    if vw:
        warn.append(vw)
    cracks = rep.get("cracks") or []
    if cracks:
        c = cracks[0]
        x, y, z = c["location_mm"]
        warn.append(f"{len(cracks)} crack(s) inside a wall (mesh edges inside grouped faces), longest "
                    f"{c['length_mm']:.3g} mm ({c['length_t']:.3g} t) in group {c['group']} at ({x:.1f}, {y:.1f}, {z:.1f}) mm")  # fmt: skip
    why = rep.get("pairing", {}).get("why", "")
    if "WARNING: " in why:
        warn.append(why.split("WARNING: ", 1)[1])
    if rep.get("weak_groups"):
        warn.append(f"{len(rep['weak_groups'])} group(s) held by one or two nodes (a mechanism)")
    return {"solvable": nc == 1, "status": status, "warnings": warn}


def _group_estimates(model, groups) -> list:
    """``(t * A, A, t)`` of every group without a shell: a ray from every sample point of
    each side, inwards along the normal (one batched cast for all groups); the samples
    whose ray first meets the other side are opposed, and their hit distance is the
    thickness there (both sides averaged)."""
    v, f, fid = np.asarray(model.tri_vertices, float), np.asarray(model.tri_faces), np.asarray(model.tri_face_id)
    eps = 1e-6 * float(model.diag)
    s = model.sample_points.shape[1]
    orig, dirs, side_of, want = [], [], [], []
    sides = [(k, own, other) for k, (a, b) in enumerate(groups) for own, other in ((a, b), (b, a))]
    for i, (_, own, other) in enumerate(sides):
        pts, nrm = model.sample_points[list(own)].reshape(-1, 3), model.sample_normals[list(own)].reshape(-1, 3)
        orig.append(pts - eps * nrm)
        dirs.append(-nrm)
        side_of.append(np.full(len(pts), i))
    hit, d = first_hits(v, f, np.concatenate(orig), np.concatenate(dirs))
    side_of = np.concatenate(side_of)
    hit_face = np.where(hit >= 0, fid[np.maximum(hit, 0)], -1)
    out = []
    for k in range(len(groups)):
        vols, areas, ts = [], [], []
        for i in (2 * k, 2 * k + 1):
            _, own, other = sides[i]
            sel = side_of == i
            opp = np.isin(hit_face[sel], np.asarray(other))
            w = np.repeat(model.area[list(own)] / s, s)
            areas.append(float(np.sum(w[opp])))
            vols.append(float(np.sum(w[opp] * d[sel][opp])))
            ts.append(float(np.median(d[sel][opp])) if opp.any() else 0.0)
        out.append((0.5 * (vols[0] + vols[1]), 0.5 * (areas[0] + areas[1]), 0.5 * (ts[0] + ts[1])))
    return out


def wall_sets(n_groups: int, links) -> list:
    """Connected sets of groups given the links between them (sorted lists)."""
    parent = list(range(n_groups))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in links:
        ra, rb = find(int(a)), find(int(b))
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    sets: dict = {}
    for i in range(n_groups):
        sets.setdefault(find(i), []).append(i)
    return sorted(sets.values())


def _group_links(model, groups) -> set:
    """Pairs of groups whose faces are adjacent in the solid, directly or via one lateral face."""
    owner = {f: k for k, (a, b) in enumerate(groups) for f in (*a, *b)}
    nbr: dict = {}
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        nbr.setdefault(int(i), set()).add(int(j))
        nbr.setdefault(int(j), set()).add(int(i))
    links = set()
    for f, k in owner.items():
        for g in nbr.get(f, ()):
            reach = [g] if g in owner else [g, *nbr.get(g, ())]
            for h in reach:
                kh = owner.get(h)
                if kh is not None and kh != k:
                    links.add((min(k, kh), max(k, kh)))
    return links


def cheap_checks(model, comp, rel_tol: float = 0.05) -> dict:
    """Label-free checks of a grouping that need no shell (``best`` ranks by them first).

    Returns
    -------
    dict
        ``n_groups``; ``volume_ratio_est`` (``sum t * A`` over the groups, both sides'
        opposed sample area times the side-to-side distance, averaged, over the solid
        volume); ``n_wall_sets`` (connected sets of the groups' face graph, groups linked
        by solid adjacency directly or through one lateral face: more than one means the
        shell cannot be one piece); ``n_thickness_classes`` (group thicknesses merged
        within ``rel_tol``).
    """
    groups = list(comp.groups)
    if not groups:
        return {"n_groups": 0, "volume_ratio_est": 0.0, "n_wall_sets": 0, "n_thickness_classes": 0}
    est = _group_estimates(model, groups)
    vol = float(getattr(model, "volume", math.nan))
    ts = sorted(t for _, _, t in est if t > 0)
    n_cls, start = 0, None
    for t in ts:
        if start is None or t > start * (1 + rel_tol):
            n_cls, start = n_cls + 1, t
    return {"n_groups": len(groups),
            "volume_ratio_est": float(sum(v for v, _, _ in est) / vol) if vol > 0 else None,
            "n_wall_sets": len(wall_sets(len(groups), _group_links(model, groups))),
            "n_thickness_classes": n_cls}  # fmt: skip
