"""Quality report of a shell: components against wall sets, open junctions, weak groups, volume.

>>> wall_sets(3, [(0, 1)])
[[0, 1], [2]]
"""

from __future__ import annotations

import math

import numpy as np

from midsurf_lib.shellcheck.quality import _group_links, wall_sets

__all__ = ["wall_sets", "shell_report", "format_report", "format_candidate"]


def _boundary_nodes(tris: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    return np.unique(u[cnt == 1])


def _nearest(pa: np.ndarray, pb: np.ndarray) -> tuple[float, np.ndarray]:
    from scipy.spatial import cKDTree

    d, j = cKDTree(pb).query(pa)
    i = int(np.argmin(d))
    return float(d[i]), 0.5 * (pa[i] + pb[j[i]])


def shell_report(model, shell, comp=None, pairing: dict | None = None) -> dict:
    """Quality report of a shell model (plain JSON types).

    Keys: ``n_components``, ``n_wall_sets`` (groups linked through solid adjacency;
    one connected shell component per wall set is the goal), ``components`` (groups of
    each component), ``open_junctions`` (every pair of adjacent groups whose meshes do
    not share nodes, and every junction the builder reports as open, with the smallest
    boundary distance [mm], its size in thicknesses and the location: the midpoint of
    the closest boundary points), ``weak_groups`` (groups that share only one or two
    nodes with the rest of the shell: a mechanism in a free-free solve), ``volume_ratio`` (``sum t * A`` of the shell over the
    solid volume), ``area_mm2``, ``thickness_classes`` (thickness, area share), counts.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from midsurf_lib.midsurface import thickness_classes

    groups = shell.groups
    nodes, tris = np.asarray(shell.nodes), np.asarray(shell.triangles)
    gid = np.asarray(shell.group_id)
    n = len(nodes)
    r = np.concatenate([tris[:, 0], tris[:, 1], tris[:, 2]])
    c = np.concatenate([tris[:, 1], tris[:, 2], tris[:, 0]])
    _, lab = connected_components(coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)), directed=False)
    tri_comp = lab[tris[:, 0]]
    comp_ids = np.unique(tri_comp)
    built = sorted({int(g) for g in gid})
    comp_groups = [sorted({int(g) for g in gid[tri_comp == k]}) for k in comp_ids]
    links = {(a, b) for a, b in _group_links(model, groups) if a in built and b in built}
    sets = [s for s in wall_sets(len(groups), links) if s[0] in built or any(g in built for g in s)]
    group_comps = {g: {int(k) for k in np.unique(tri_comp[gid == g])} for g in built}
    bnd = _boundary_nodes(tris) if len(tris) else np.zeros(0, int)
    is_b = np.zeros(n, bool)
    is_b[bnd] = True

    def bnodes(mask_tris):
        ids = np.unique(tris[mask_tris])
        ids = ids[is_b[ids]]
        return ids if len(ids) else np.unique(tris[mask_tris])

    t_g = {k: float(info.thickness) for k, info in enumerate(shell.group_info)}
    opened: dict = {}
    for a, b in sorted(links):
        if group_comps[a] & group_comps[b]:
            continue  # the two groups share a component: connected (possibly through others)
        d, loc = _nearest(nodes[bnodes(gid == a)], nodes[bnodes(gid == b)])
        opened[(a, b)] = (d, loc)
    gnodes = {g: np.unique(tris[gid == g]) for g in built}
    for g in shell.gaps:
        key = (min(g.group_a, g.group_b), max(g.group_a, g.group_b))
        if key in opened or g.group_a not in group_comps or g.group_b not in group_comps:
            continue
        if g.group_a != g.group_b and np.intersect1d(gnodes[g.group_a], gnodes[g.group_b]).size:
            # the builder's gap is between two pieces of these groups that do not meet, but
            # other pieces of the same two groups share nodes: the junction is joined (a
            # hold by one or two nodes only is reported under weak_groups)
            continue
        if g.group_a == g.group_b:
            cs = sorted(group_comps[g.group_a])
            if len(cs) < 2:
                continue
            m0 = (gid == g.group_a) & (tri_comp == cs[0])
            m1 = (gid == g.group_a) & (tri_comp != cs[0])
        else:
            m0, m1 = gid == g.group_a, gid == g.group_b
        d, loc = _nearest(nodes[bnodes(m0)], nodes[bnodes(m1)])
        opened[key] = (float(g.size) if g.connected else d, loc)
    # groups held to the rest by one or two nodes only: a point or a hinge, a mechanism
    weak = []
    if len(built) > 1:
        node_groups = np.zeros(n, dtype=np.int64)
        for g in built:
            node_groups[gnodes[g]] += 1
        for g in built:
            shared = gnodes[g][node_groups[gnodes[g]] > 1]
            if 0 < len(shared) <= 2:
                weak.append({"group": int(g), "shared_nodes": int(len(shared)),
                             "location_mm": [round(float(x), 3) for x in nodes[shared].mean(axis=0)]})  # fmt: skip
    open_j = []
    for (a, b), (d, loc) in sorted(opened.items(), key=lambda kv: -kv[1][0]):
        t = max(t_g.get(a, math.nan), t_g.get(b, math.nan))
        open_j.append({"groups": [a, b], "size_mm": round(d, 4), "size_t": round(d / t, 3) if t > 0 else None,
                       "location_mm": [round(float(x), 3) for x in loc],
                       "faces_a": list(groups[a][0]) + list(groups[a][1]), "faces_b": list(groups[b][0]) + list(groups[b][1])})  # fmt: skip
    areas = shell.areas()
    cls, values = thickness_classes(shell.thickness, shell.config.thickness_tol)
    share = np.bincount(cls, weights=areas, minlength=len(values)) / max(areas.sum(), 1e-300)
    order = np.argsort(-share)
    vol = float(getattr(model, "volume", math.nan))
    from midsurf_lib.shellcheck.build import group_runs
    from midsurf_lib.shellcheck.quality import wall_cracks

    cracks = wall_cracks(model, shell)
    n_lat = len(comp.lateral_faces(model.n_faces)) if comp is not None else None
    rep = {
        "model": model.name,
        "n_faces": int(model.n_faces),
        "pairing": pairing or {},
        "n_groups": len(groups),
        "n_groups_built": len(built),
        "failed_groups": [[int(k), s] for k, s in shell.failed_groups],
        "n_non_bipartite": len(shell.skipped),
        "n_lateral_faces": n_lat,
        "element_size_mm": round(float(shell.element_size), 4),
        "n_nodes": int(shell.n_nodes),
        "n_triangles": int(shell.n_triangles),
        "n_components": int(len(comp_ids)),
        "n_wall_sets": len(sets),
        "connected_as_walls": bool(len(comp_ids) == len(sets)),
        "wall_sets": sets,
        "components": comp_groups,
        "open_junctions": open_j,
        "weak_groups": weak,
        "cracks": cracks,
        "group_runs": group_runs(gid),
        "area_mm2": float(areas.sum()),
        "shell_volume_mm3": float(shell.volume()),
        "solid_volume_mm3": vol,
        "volume_ratio": float(shell.volume() / vol) if vol > 0 else None,
        "thickness_range_mm": [float(np.min(shell.thickness)), float(np.max(shell.thickness))],
        "thickness_classes": [[float(values[k]), round(float(share[k]), 4)] for k in order],
        "unmeshed_faces": list(shell.unmeshed_faces),
        "timings_s": {k: round(float(v), 3) for k, v in shell.timings.items()},
    }
    from midsurf_lib.shellcheck.quality import shell_verdict

    rep["verdict"] = shell_verdict(rep)
    return rep


def format_candidate(c: dict) -> str:
    """One candidate of ``best`` in the text report: built, ranked out, or failed with the reason."""
    if c.get("status") == "failed":
        return f"{c['source']}: failed ({c['error']})"
    if c.get("status") == "same":
        return f"{c['source']}: the same groups as {c['same_as']}"
    if c.get("status") == "not paired":
        return f"{c['source']}: not paired ({c['reason']})"
    est = c.get("volume_ratio_est")
    cheap = f"est. tA/V {'-' if est is None else format(est, '.3f')}, {c.get('n_wall_sets', '?')} wall set(s)"
    if c.get("status") != "built":
        return f"{c['source']}: not built ({cheap}; {c.get('reason', 'ranked below the built ones')})"
    vr = c.get("volume_ratio")
    conn = "one piece" if c["n_components"] == 1 else (
        f"{c['n_components']} pieces" + ("" if c["connected_as_walls"] else " NOT per wall set"))  # fmt: skip
    return (f"{c['source']}: built, {conn}, tA/V {'-' if vr is None else format(vr, '.3f')}, {c.get('weak_groups', 0)} weak, "
            f"{c['open_junctions']} open, {c.get('cracks', 0)} crack(s)")


def format_report(rep: dict, max_classes: int = 6, max_junctions: int = 12) -> str:
    """Human-readable form of :func:`shell_report`."""
    from midsurf_lib.shellcheck.quality import shell_verdict

    src = rep.get("pairing", {}).get("source", "?")
    verdict = rep.get("verdict") or shell_verdict(rep)
    lines = [
        f"{rep['model']}: {rep['n_faces']} faces, groups from {src}: {rep['n_groups']} groups "
        f"({rep['n_groups_built']} built), {rep.get('n_lateral_faces')} lateral faces, {rep['n_non_bipartite']} non-bipartite",
        f"  shell: {rep['n_nodes']} nodes, {rep['n_triangles']} triangles, element size {rep['element_size_mm']:.3g} mm",
        f"  components: {rep['n_components']} (wall sets: {rep['n_wall_sets']}) -> {verdict['status']}",
    ]
    cands = rep.get("pairing", {}).get("candidates")
    if cands:
        lines.append("  candidates: " + "; ".join(format_candidate(c) for c in cands))
        if rep["pairing"].get("why"):
            lines.append(f"  chosen: {rep['pairing']['why']}")
    done = rep.get("pairing", {}).get("completed_faces")
    if done:
        lines.insert(1, f"  completed: {len(done)} lateral face(s) added to the side they continue: "
                        + ", ".join(f"{c['face']} -> group {c['group']}{c['side']} ({c['thickness_mm']:.3g} mm)" for c in done[:8])
                        + (" ..." if len(done) > 8 else ""))  # fmt: skip
    vr = rep.get("volume_ratio")
    lines.append(f"  t*A_shell = {rep['shell_volume_mm3']:.6g} mm^3 vs solid V = {rep['solid_volume_mm3']:.6g} mm^3"
                 + (f" (ratio {vr:.3f})" if vr is not None else ""))
    cls = rep["thickness_classes"]
    shown = ", ".join(f"{t:.3g} mm ({100 * s:.1f} %)" for t, s in cls[:max_classes])
    lines.append(f"  thickness classes: {len(cls)}: {shown}{' ...' if len(cls) > max_classes else ''}")
    if rep["failed_groups"]:
        lines.append("  groups without surface: " + "; ".join(f"{k} ({s})" for k, s in rep["failed_groups"]))
    oj = rep["open_junctions"]
    if oj:
        lines.append(f"  OPEN JUNCTIONS: {len(oj)}")
        for j in oj[:max_junctions]:
            a, b = j["groups"]
            x, y, z = j["location_mm"]
            lines.append(f"    groups {a} and {b}: gap {j['size_mm']:.3g} mm ({j['size_t']} t) at ({x:.1f}, {y:.1f}, {z:.1f}) mm")
        if len(oj) > max_junctions:
            lines.append(f"    ... {len(oj) - max_junctions} more (see the JSON report)")
    else:
        lines.append("  open junctions: none")
    for w in rep.get("weak_groups", []):
        x, y, z = w["location_mm"]
        lines.append(f"  WEAKLY ATTACHED: group {w['group']} shares only {w['shared_nodes']} node(s) with the rest, at "
                     f"({x:.1f}, {y:.1f}, {z:.1f}) mm (a mechanism in a modal check)")  # fmt: skip
    if rep["unmeshed_faces"]:
        lines.append(f"  faces gmsh did not mesh: {rep['unmeshed_faces']}")
    lines += [f"  WARNING: {w}" for w in verdict["warnings"] if "one or two nodes" not in w]  # weak: listed above
    return "\n".join(lines)
