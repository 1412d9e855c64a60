"""From a STEP file to a checked shell model: groups, mid-surface, quality report, modal check.

This module is the library behind ``midsurf midsurface`` and ``midsurf modal``
(:mod:`midsurf_lib.cli.shell`); every step is a plain function so a notebook can run
the same chain and look at the intermediate results.

Chain
-----
1. **Groups** (:func:`groups_for`): from a pairing source (the shipped MidSurfNet
   checkpoint, or one of the rule-based pipelines of :mod:`midsurf_lib.baselines.rules`)
   or from a file (:func:`read_groups_file`: a MidSurf label file of support relations,
   composed with Algorithm 1, or the JSON that ``midsurf pair --json`` writes).
2. **Element size** (:func:`default_element_size`): from the dominant wall thickness
   ``t`` and the bounding-box diagonal ``L`` of the part, ``h = clip(L / 80, t, 4 t)``
   (at least one thickness, so the shell is no finer than the theory it stands for; at
   most four, so a flange a few thicknesses wide still gets elements across it), and a
   budget of :data:`DEFAULT_MAX_ELEMENTS` triangles on top (the builder coarsens ``h``
   to meet it).
3. **Mid-surface** (:func:`midsurf_lib.midsurface.build_midsurface`, joined).
4. **Report** (:func:`shell_report`): connected components against the *wall sets*
   (groups linked by solid adjacency, directly or through one lateral face: the walls
   that should form one connected shell), every open junction with its size and
   location, ``t * A_shell`` against the solid volume, thickness classes.
5. **Modal check** (:func:`modal_check`): free-free modes of the shell (pyfe3d
   Tria3DSG) and, when it fits the budget, of the solid (P2 tetrahedra), matched by MAC;
   rigid-body modes are counted on both.

>>> wall_sets(3, [(0, 1)])
[[0, 1], [2]]
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = [
    "PAIRING_SOURCES",
    "BEST_CANDIDATES",
    "BEST_CHOICES",
    "DEFAULT_MAX_ELEMENTS",
    "SOLID_DOF_PER_VOLUME",
    "ThicknessSummary",
    "read_groups_file",
    "groups_for",
    "shell_quality_key",
    "best_shell",
    "best_rule_shell",
    "wall_thickness",
    "print_thickness",
    "default_element_size",
    "build_shell",
    "wall_sets",
    "shell_report",
    "format_report",
    "estimate_solid_dof",
    "modal_check",
    "modal_markdown",
    "modal_figure",
]

#: Where groups can come from: the shipped scorer or a rule-based pipeline.
PAIRING_SOURCES = ("model", "midsurfer", "classical", "woo")
#: Rule pipelines ``--pairing best-rule`` tries; the shell that checks out best is kept.
BEST_RULE_CANDIDATES = ("midsurfer", "classical", "woo")
#: Sources ``--pairing best`` tries: the shipped model first, then every rule pipeline.
BEST_CANDIDATES = ("model",) + BEST_RULE_CANDIDATES
#: ``--pairing`` choices that build several shells and keep the best (:func:`best_shell`).
BEST_CHOICES = {"best": BEST_CANDIDATES, "best-rule": BEST_RULE_CANDIDATES}
#: Default triangle budget of ``midsurf midsurface`` (the builder coarsens h to meet it).
DEFAULT_MAX_ELEMENTS = 15_000
#: P2 solid degrees of freedom per ``V / h^3`` (measured on gmsh meshes of real parts:
#: 48-49 at one element through the thickness, 31 at two); used to skip solids that do
#: not fit the budget before meshing them.
SOLID_DOF_PER_VOLUME = 50.0


# ----------------------------------------------------------------------------- groups


def read_groups_file(path: str | Path, n_faces: int):
    """Face groups from a file: a MidSurf label file (``.txt``) or a pairing JSON.

    A ``.txt`` file holds support relations, one ``i j`` per line (the MidSurf format);
    they are composed into groups (Algorithm 1). A ``.json`` file is what
    ``midsurf pair --json`` writes (its ``groups`` list, ``[[A, B], ...]``); a
    ``support_relations`` list is used when it has no ``groups``.

    Returns
    -------
    Composition
    """
    import json

    from midsurf_lib.compose import Composition, compose
    from midsurf_lib.dataset import parse_relations

    path = Path(path)
    if not path.is_file():
        raise MidSurfError(f"{path}: groups file not found")
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise MidSurfError(f"{path}: not valid JSON ({exc})") from None
        if isinstance(data, dict) and data.get("groups"):
            groups = []
            for k, g in enumerate(data["groups"]):
                try:
                    a, b = g
                    a, b = tuple(sorted(int(f) for f in a)), tuple(sorted(int(f) for f in b))
                except (TypeError, ValueError):
                    raise MidSurfError(f"{path}: group {k} is not a pair of face-id lists") from None
                bad = [f for f in a + b if not 0 <= f < n_faces]
                if bad:
                    raise MidSurfError(f"{path}: group {k}: face id {bad[0]} out of range (model has {n_faces} faces)")
                groups.append((a, b) if a[0] < b[0] else (b, a))
            groups.sort(key=lambda g: g[0][0])
            nb = tuple(tuple(int(f) for f in c) for c in data.get("non_bipartite", []))
            return Composition(groups=tuple(groups), non_bipartite=nb)
        rel = data.get("support_relations") if isinstance(data, dict) else None
        if not rel:
            raise MidSurfError(f"{path}: JSON has neither 'groups' nor 'support_relations'")
        edges = np.array([[int(r[0]), int(r[1])] for r in rel], dtype=np.int64)
        if edges.size and (edges.min() < 0 or edges.max() >= n_faces):
            raise MidSurfError(f"{path}: a face id is out of range (model has {n_faces} faces)")
        return compose(edges)
    return compose(parse_relations(text, str(path), n_faces=n_faces))


def groups_for(model, source: str = "model", groups_file=None, checkpoint=None, theta=None, features=None,
               complete: bool = False):
    """Face groups of a model and where they came from.

    Parameters
    ----------
    model : midsurf_lib.brep.Model
    source : str
        One of :data:`PAIRING_SOURCES`; ignored when ``groups_file`` is given.
    groups_file : path, optional
        See :func:`read_groups_file`.
    checkpoint, theta
        For ``source="model"``: the checkpoint (default: the shipped one) and an
        optional threshold.
    features : PairFeatures, optional
        Reused when given (the rule pipelines and the scorer need them).
    complete : bool
        Add to the source's groups the lateral faces that continue one of their sides
        at another thickness (:func:`midsurf_lib.midsurface.complete_groups`; a recess
        or pad the source left out would be a hole in the shell). Not applied to a
        groups file. The faces added are listed under ``completed_faces``.

    Returns
    -------
    (Composition, dict)
        The groups and a description: ``source``, seconds, and what the pipeline
        reported (the thickness it used, for the rules).
    """
    t0 = time.perf_counter()
    if groups_file is not None:
        comp = read_groups_file(groups_file, model.n_faces)
        return comp, {"source": f"file {groups_file}", "seconds": time.perf_counter() - t0}
    if source not in PAIRING_SOURCES:
        raise MidSurfError(f"unknown pairing source {source!r}; choose from {', '.join(PAIRING_SOURCES)} or give --groups FILE")
    if features is None:
        from midsurf_lib.features import FeatureConfig, compute_features

        features = compute_features(model, FeatureConfig())
    if source == "model":
        from midsurf_lib.pipeline import load_scorer, pair_model

        scorer = load_scorer(checkpoint)
        res = pair_model(model, scorer, theta=theta, features=features)
        info = {"source": f"MidSurfNet ({scorer.info.get('checkpoint')})", "theta": res.theta}
        comp = res.composition
    else:
        from midsurf_lib.baselines import rules

        cfg = {"midsurfer": rules.MidSurferConfig, "classical": rules.ClassicalConfig, "woo": rules.WooConfig}[source]()
        res = rules.run(model, features, cfg)
        if res.failed:
            raise MidSurfError(f"{model.name}: the {source} pipeline found no groups ({res.reason})")
        comp = res.composition()
        info = {"source": f"rules:{source}"}
        if res.info.get("thickness") is not None:
            info["rule_thickness_mm"] = float(res.info["thickness"])
    if complete and comp.groups:
        from midsurf_lib.midsurface import complete_groups

        comp, added = complete_groups(model, comp)
        info["completed_faces"] = [{"face": f, "group": k, "side": "AB"[s], "thickness_mm": t, "coverage": c}
                                   for f, k, s, t, c in added]  # fmt: skip
    info["seconds"] = time.perf_counter() - t0
    return comp, info


def shell_quality_key(rep: dict) -> tuple:
    """Sort key of a :func:`shell_report`, best first (uses no labels, only the solid).

    In order: one connected component per wall set; ``t * A`` of the shell close to the
    solid volume (``|1 - ratio|`` in steps of 0.05, so walls left out weigh more than a
    small difference); no group held by only one or two nodes (a mechanism, see
    ``weak_groups``); fewer open junctions; then the exact volume deviation.
    """
    vr = rep.get("volume_ratio")
    dev = abs(1.0 - vr) if vr is not None else math.inf
    return (not rep["connected_as_walls"], round(dev / 0.05) if math.isfinite(dev) else math.inf,
            len(rep.get("weak_groups", [])) > 0, len(rep["open_junctions"]), dev)  # fmt: skip


def best_shell(model, features, candidates=BEST_CANDIDATES, checkpoint=None, theta=None, complete: bool = False,
               **build_kw):
    """Groups from every candidate source, a shell for each, the best by :func:`shell_quality_key`.

    The candidates are pairing sources (:data:`PAIRING_SOURCES`); all are judged by the
    same label-free checks of their shells, so the model's grouping competes with the
    rule pipelines on equal terms (``checkpoint`` and ``theta`` are for ``"model"``;
    ``complete`` as in :func:`groups_for`, for every candidate). Ties keep the earlier
    candidate.

    Returns
    -------
    (Composition, ShellModel, dict report)
        The report's ``pairing`` names the winner and lists every candidate
        (connected, open junctions, weak groups, volume ratio, or the error).
    """
    tried, best = [], None
    t0 = time.perf_counter()
    for name in candidates:
        label = "model" if name == "model" else f"rules:{name}"
        try:
            comp, info = groups_for(model, name, checkpoint=checkpoint, theta=theta, features=features, complete=complete)
            shell = build_shell(model, comp, **build_kw)
        except MidSurfError as exc:
            tried.append({"source": label, "error": str(exc)[:200]})
            continue
        rep = shell_report(model, shell, comp, info)
        tried.append({"source": label, "n_groups": rep["n_groups"], "connected_as_walls": rep["connected_as_walls"],
                      "open_junctions": len(rep["open_junctions"]), "weak_groups": len(rep["weak_groups"]),
                      "volume_ratio": rep["volume_ratio"], "completed_faces": len(info.get("completed_faces", []))})  # fmt: skip
        if best is None or shell_quality_key(rep) < shell_quality_key(best[2]):
            best = (comp, shell, rep)
    if best is None:
        raise MidSurfError(f"{model.name}: no pairing source gave a shell (" + "; ".join(t["error"] for t in tried) + ")")
    comp, shell, rep = best
    rep["pairing"] = {**rep["pairing"], "source": rep["pairing"]["source"] + " (best of " + ", ".join(candidates) + ")",
                      "candidates": tried, "seconds": time.perf_counter() - t0}  # fmt: skip
    return comp, shell, rep


def best_rule_shell(model, features, candidates=BEST_RULE_CANDIDATES, **build_kw):
    """:func:`best_shell` over the rule pipelines only (``--pairing best-rule``)."""
    return best_shell(model, features, candidates, **build_kw)


# -------------------------------------------------------------------------- thickness


@dataclass(frozen=True)
class ThicknessSummary:
    """Wall thicknesses of a part, from the histogram of opposing-face distances.

    Attributes
    ----------
    modes : tuple of (thickness [mm], weight)
        Dominant thicknesses, strongest first; weight = fraction of the opposing area.
    bin_edges, histogram : float arrays
        Area-weighted histogram of candidate pair distances (log-spaced bins).
    """

    modes: tuple
    bin_edges: np.ndarray
    histogram: np.ndarray

    @property
    def dominant(self) -> float | None:
        return self.modes[0][0] if self.modes else None

    @property
    def thinnest(self) -> float | None:
        return min(t for t, _ in self.modes) if self.modes else None

    def text_histogram(self, width: int = 40, max_rows: int = 16) -> str:
        """A terminal histogram: one line per non-empty bin (merged to ``max_rows``)."""
        h, e = np.asarray(self.histogram, float), np.asarray(self.bin_edges, float)
        if h.size == 0 or h.sum() <= 0:
            return "  (no opposing face pairs: no wall thickness found)"
        nz = np.flatnonzero(h > 0)
        lo, hi = nz[0], nz[-1] + 1
        h, e = h[lo:hi], e[lo : hi + 1]
        if len(h) > max_rows:
            k = math.ceil(len(h) / max_rows)
            n = math.ceil(len(h) / k)
            h = np.array([h[i * k : (i + 1) * k].sum() for i in range(n)])
            e = np.array([e[min(i * k, len(e) - 1)] for i in range(n)] + [e[-1]])
        frac = h / h.sum()
        top = frac.max()
        lines = []
        for a, b, f in zip(e[:-1], e[1:], frac):
            bar = "#" * int(round(width * f / top)) if f > 0 else ""
            lines.append(f"  {a:8.3f} - {b:8.3f} mm | {bar:<{width}s} {100 * f:5.1f} %")
        return "\n".join(lines)


def wall_thickness(model, features=None) -> ThicknessSummary:
    """Dominant wall thickness(es) of a model (the rule baselines' thickness detection).

    Candidate pairs are opposing, non-adjacent faces that overlap in projection; their
    distances are binned on a log scale weighted by the overlapping area, and the modes
    of the histogram are the wall thicknesses
    (:func:`midsurf_lib.baselines.rules.detect_thickness`).
    """
    from midsurf_lib.baselines.rules import detect_thickness

    if features is None:
        from midsurf_lib.features import FeatureConfig, compute_features

        features = compute_features(model, FeatureConfig())
    tm = detect_thickness(model, features)
    modes = tuple((float(v), float(w)) for v, w in zip(tm.values, tm.weights))
    return ThicknessSummary(modes, np.asarray(tm.bin_edges, float), np.asarray(tm.histogram, float))


def print_thickness(model, file=None) -> ThicknessSummary:
    """Print the dominant wall thickness(es) and the thickness histogram (``midsurf info``)."""
    import sys

    file = file or sys.stdout
    ts = wall_thickness(model)
    if ts.modes:
        modes = ", ".join(f"{t:.4g} mm ({100 * w:.0f} % of the opposing area)" for t, w in ts.modes)
        print(f"  wall thickness: dominant {ts.dominant:.4g} mm; modes {modes}", file=file)
    else:
        print("  wall thickness: none found (no opposing, overlapping face pairs)", file=file)
    print("  thickness histogram (area-weighted distances of opposing face pairs):", file=file)
    print(ts.text_histogram(), file=file)
    return ts


def _group_thickness(model, comp) -> float | None:
    """Area-weighted median distance between the sides of the groups (centroid distances)."""
    vals, w = [], []
    for a, b in comp.groups:
        ca = np.average(model.centroid[list(a)], axis=0, weights=model.area[list(a)])
        nb = model.sample_points[list(b)].reshape(-1, 3)
        d = np.min(np.linalg.norm(nb - ca, axis=1))
        vals.append(d)
        w.append(float(model.area[list(a)].sum()))
    if not vals:
        return None
    order = np.argsort(vals)
    cw = np.cumsum(np.asarray(w)[order])
    return float(np.asarray(vals)[order][np.searchsorted(cw, 0.5 * cw[-1])])


def default_element_size(thickness_mm: float, diagonal_mm: float) -> float:
    """Default shell element size [mm]: ``clip(diagonal / 80, t, 4 t)``.

    >>> default_element_size(2.0, 172.7)
    2.15875
    >>> default_element_size(0.8, 1000.0)
    3.2
    """
    t = float(thickness_mm)
    if not (math.isfinite(t) and t > 0):
        raise MidSurfError(f"element size: thickness must be positive, got {thickness_mm!r}")
    return float(min(max(float(diagonal_mm) / 80.0, t), 4.0 * t))


def build_shell(model, comp, mesh_size: float | None = None, thickness_mm: float | None = None,
                max_elements: int = DEFAULT_MAX_ELEMENTS, config=None):
    """Joined mid-surface of ``comp`` with the default (or given) element size.

    ``thickness_mm`` sets the default size (``None``: the dominant wall thickness of the
    part, else the groups' median side distance). Returns the
    :class:`~midsurf_lib.midsurface.ShellModel`.
    """
    import dataclasses

    from midsurf_lib.midsurface import MidSurfaceConfig, build_midsurface

    if not comp.groups:
        raise MidSurfError(f"{model.name}: no face groups to build a mid-surface from"
                           + (f" ({len(comp.non_bipartite)} non-bipartite component(s))" if comp.non_bipartite else ""))
    if mesh_size is None:
        t = thickness_mm if thickness_mm else _group_thickness(model, comp)
        mesh_size = default_element_size(t, float(model.diag)) if t else None
    base = config or MidSurfaceConfig()
    cfg = dataclasses.replace(base, element_size=mesh_size, max_elements=int(max_elements))
    return build_midsurface(model, comp, config=cfg)


# ----------------------------------------------------------------------------- report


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
    for g in shell.gaps:
        key = (min(g.group_a, g.group_b), max(g.group_a, g.group_b))
        if key in opened or g.group_a not in group_comps or g.group_b not in group_comps:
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
    gnodes = {g: np.unique(tris[gid == g]) for g in built}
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
    n_lat = len(comp.lateral_faces(model.n_faces)) if comp is not None else None
    return {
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
        "area_mm2": float(areas.sum()),
        "shell_volume_mm3": float(shell.volume()),
        "solid_volume_mm3": vol,
        "volume_ratio": float(shell.volume() / vol) if vol > 0 else None,
        "thickness_range_mm": [float(np.min(shell.thickness)), float(np.max(shell.thickness))],
        "thickness_classes": [[float(values[k]), round(float(share[k]), 4)] for k in order],
        "unmeshed_faces": list(shell.unmeshed_faces),
        "timings_s": {k: round(float(v), 3) for k, v in shell.timings.items()},
    }


def format_report(rep: dict, max_classes: int = 6, max_junctions: int = 12) -> str:
    """Human-readable form of :func:`shell_report`."""
    src = rep.get("pairing", {}).get("source", "?")
    lines = [
        f"{rep['model']}: {rep['n_faces']} faces, groups from {src}: {rep['n_groups']} groups "
        f"({rep['n_groups_built']} built), {rep.get('n_lateral_faces')} lateral faces, {rep['n_non_bipartite']} non-bipartite",
        f"  shell: {rep['n_nodes']} nodes, {rep['n_triangles']} triangles, element size {rep['element_size_mm']:.3g} mm",
        f"  components: {rep['n_components']} (wall sets: {rep['n_wall_sets']}) -> "
        + ("connected" if rep["connected_as_walls"] and rep["n_components"] == 1 else
           "one component per wall set" if rep["connected_as_walls"] else "NOT CONNECTED"),
    ]
    cands = rep.get("pairing", {}).get("candidates")
    if cands:
        def _cand(c):
            if "error" in c:
                return f"{c['source']}: failed"
            vr = c.get("volume_ratio")
            return (f"{c['source']}: {'connected' if c['connected_as_walls'] else 'NOT connected'}, tA/V "
                    f"{'-' if vr is None else format(vr, '.3f')}, {c.get('weak_groups', 0)} weak, {c['open_junctions']} open")
        lines.append("  candidates: " + "; ".join(_cand(c) for c in cands))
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
    return "\n".join(lines)


# ------------------------------------------------------------------------------ modal


def estimate_solid_dof(volume_mm3: float, h_mm: float) -> int:
    """Rough P2 solid DOF count of a gmsh mesh at size ``h``: ``50 V / h^3``."""
    return int(SOLID_DOF_PER_VOLUME * float(volume_mm3) / float(h_mm) ** 3)


def _rigid_summary(res) -> dict:
    return {"n_rigid": int(res.n_rigid), "max_rigid_hz": float(res.max_rigid_hz), "rigid_ok": bool(res.rigid_ok),
            "n_components": int(res.mesh_info.get("n_components", 1))}  # fmt: skip


def modal_check(step_path, model, shell, thickness_mm: float, n_modes: int = 6, shell_only: bool = False,
                max_solid_dof: int = 500_000, solid_h_factors=(0.5, 1.0, 1.5), eig_tol: float = 1e-8) -> dict:
    """Free-free modes of a shell model and (budget permitting) of its solid reference.

    Parameters
    ----------
    step_path : path
        The STEP file (the solid reference is meshed from it).
    model : Model
    shell : midsurf_lib.midsurface.ShellModel
    thickness_mm : float
        Thinnest relevant wall; the solid mesh size is ``f * thickness_mm`` for the
        first factor ``f`` in ``solid_h_factors`` whose estimated DOF count
        (:func:`estimate_solid_dof`) fits ``max_solid_dof`` (P2 tetrahedra are within
        about 0.5 % in bending at one element through the thickness, see
        ``../shared/notes/fea-probe.md``); when none fits, the solid is skipped.
    n_modes : int
        Elastic modes compared.
    shell_only : bool
        Skip the solid reference.

    Returns
    -------
    dict
        ``shell`` and ``solid`` (frequencies, rigid-body count, DOF, seconds) and, with
        both, ``comparison`` (per-mode shell/solid frequency, relative error, MAC,
        matching, ``freq_rel`` over the compared modes) and ``mac`` (matrix). The
        modal results themselves are under ``_results`` (not JSON).
    """
    from midsurf_lib.fea import FEAConfig, ShellMesh, compare_modes, mac_matrix, shell_modes, solid_modes

    cfg = FEAConfig(n_modes=int(n_modes) + 2, strict_rigid=False, eig_tol=eig_tol)
    out: dict = {"model": model.name, "n_modes": int(n_modes)}
    t0 = time.perf_counter()
    sres = shell_modes(ShellMesh.from_midsurface(shell), config=cfg)
    out["shell"] = {"frequencies_hz": sres.frequencies.tolist(), "n_dof": int(sres.n_dof),
                    "seconds": time.perf_counter() - t0, "mass_kg": float(sres.mesh_info["mass_kg"]), **_rigid_summary(sres)}  # fmt: skip
    results = {"shell": sres}
    if shell_only:
        out["solid"] = {"skipped": "--shell-only"}
    else:
        vol = float(model.volume)
        fits = [f * thickness_mm for f in solid_h_factors if estimate_solid_dof(vol, f * thickness_mm) <= max_solid_dof]
        if not fits:
            est = estimate_solid_dof(vol, solid_h_factors[-1] * thickness_mm)
            out["solid"] = {"skipped": f"estimated {est} DOF at h = {solid_h_factors[-1] * thickness_mm:.3g} mm "
                                       f"exceeds the budget of {max_solid_dof} DOF"}  # fmt: skip
        else:
            t0 = time.perf_counter()
            vres, errors = None, []
            # gmsh sometimes fails on a real part's surface mesh at one size (overlapping
            # facets) and not at a slightly smaller one: try 0.85 h, then the next size
            tries = [x for h0 in fits[:2] for x in (h0, 0.85 * h0)]
            for h in tries:
                try:
                    # solid_modes meshes at thickness_mm / 2: pass 2 h to get elements of size h
                    vres = solid_modes(step_path, thickness_mm=2.0 * h, config=cfg)
                    break
                except MidSurfError as exc:
                    errors.append(f"h {h:.3g} mm: {exc}")
                    if "gmsh failed" not in str(exc):
                        break
            if vres is None:
                out["solid"] = {"skipped": "solid reference failed: " + "; ".join(errors)}
            else:
                if errors:
                    out["solid_retries"] = errors
                out["solid"] = {"frequencies_hz": vres.frequencies.tolist(), "n_dof": int(vres.n_dof),
                                "seconds": time.perf_counter() - t0, "mesh_size_mm": h,
                                "n_tets": int(vres.mesh_info["n_elements"]), "mass_kg": float(vres.mesh_info["mass_kg"]),
                                **_rigid_summary(vres)}  # fmt: skip
                results["solid"] = vres
    if "solid" in results:
        vres = results["solid"]
        n = min(int(n_modes), len(sres.frequencies), len(vres.frequencies))
        if n >= 1:
            cmp = compare_modes(sres, vres, n=n)
            out["comparison"] = {
                "modes": [{"mode": k + 1, "shell_hz": float(cmp.shell_hz[k]), "solid_hz": float(cmp.solid_hz[k]),
                           "solid_mode": int(cmp.solid_index[k]) + 1, "rel_error": float(cmp.rel_errors[k]),
                           "mac": float(cmp.mac[k])} for k in range(n)],  # fmt: skip
                "freq_rel": cmp.freq_rel,
                "max_rel_error": float(np.max(cmp.rel_errors)),
                "matching": cmp.matching,
                "reason": cmp.reason,
                "dof_ratio": out["solid"]["n_dof"] / out["shell"]["n_dof"],
                "time_ratio": out["solid"]["seconds"] / max(out["shell"]["seconds"], 1e-9),
            }
            try:
                from midsurf_lib.fea.compare import shell_solid_translations

                ts, tv = shell_solid_translations(sres, vres)
                out["mac"] = mac_matrix(ts[:, :n], tv[:, : max(n, min(tv.shape[1], n + 2))]).tolist()
            except MidSurfError:
                out["mac"] = None
    out["_results"] = results
    return out


def modal_markdown(res: dict) -> str:
    """Markdown table of :func:`modal_check` (one row per elastic mode)."""
    sh, so = res["shell"], res.get("solid", {})
    lines = [f"### Free-free modes: {res['model']}", ""]
    lines.append(f"- shell: {sh['n_dof']} DOF, {sh['seconds']:.1f} s, {sh['n_rigid']} rigid-body modes "
                 f"({sh['n_components']} component(s))")
    if sh["n_rigid"] != 6 * sh["n_components"]:
        lines.append(f"- WARNING: {sh['n_rigid']} rigid-body modes for {sh['n_components']} component(s), expected "
                     f"{6 * sh['n_components']}: a mechanism (pieces held together at a few nodes) or a "
                     "spurious zero-energy mode; the comparison below is not trustworthy")  # fmt: skip
    if "skipped" in so:
        lines.append(f"- solid: skipped ({so['skipped']})")
    else:
        lines.append(f"- solid: {so['n_dof']} DOF (P2 tets, h {so['mesh_size_mm']:.3g} mm), {so['seconds']:.1f} s, "
                     f"{so['n_rigid']} rigid-body modes")
    lines.append("")
    cmp = res.get("comparison")
    if cmp:
        lines += ["| mode | shell [Hz] | solid [Hz] | solid mode | rel. error | MAC |", "|---:|---:|---:|---:|---:|---:|"]
        for m in cmp["modes"]:
            lines.append(f"| {m['mode']} | {m['shell_hz']:.2f} | {m['solid_hz']:.2f} | {m['solid_mode']} | "
                         f"{100 * m['rel_error']:.2f} % | {m['mac']:.3f} |")
        lines += ["", f"freq-rel (mean of {len(cmp['modes'])} modes) = {100 * cmp['freq_rel']:.2f} %, "
                      f"max {100 * cmp['max_rel_error']:.2f} %; matching by {cmp['matching']}"
                      f"{' (' + cmp['reason'] + ')' if cmp['reason'] else ''}; DOF ratio solid/shell "
                      f"{cmp['dof_ratio']:.1f}, time ratio {cmp['time_ratio']:.1f}"]
    else:
        lines += ["| mode | shell [Hz] |", "|---:|---:|"]
        lines += [f"| {k + 1} | {f:.2f} |" for k, f in enumerate(sh["frequencies_hz"][: res["n_modes"]])]
    return "\n".join(lines) + "\n"


def modal_figure(res: dict):
    """Frequency bars (shell vs solid) and the MAC matrix, as a matplotlib Figure."""
    from matplotlib.figure import Figure

    cmp = res.get("comparison")
    mac = res.get("mac")
    fig = Figure(figsize=(9.5 if mac else 5.5, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 2 if mac else 1, squeeze=False)[0]
    ax = axes[0]
    n = res["n_modes"]
    fs = np.asarray(res["shell"]["frequencies_hz"][:n])
    x = np.arange(1, len(fs) + 1)
    if cmp:
        fv = np.array([m["solid_hz"] for m in cmp["modes"]])
        fs = np.array([m["shell_hz"] for m in cmp["modes"]])
        x = np.arange(1, len(fs) + 1)
        ax.bar(x - 0.2, fv, 0.4, label="solid (P2 tets)", color="0.55")
        ax.bar(x + 0.2, fs, 0.4, label="shell (mid-surface)", color="#3060c0")
        for xi, m in zip(x, cmp["modes"]):
            ax.annotate(f"{100 * m['rel_error']:.1f}%", (xi + 0.2, m["shell_hz"]), ha="center", va="bottom", fontsize=7)
        ax.set_title(f"{res['model']}: freq-rel {100 * cmp['freq_rel']:.2f} %", fontsize=9)
    else:
        ax.bar(x, fs, 0.6, label="shell (mid-surface)", color="#3060c0")
        ax.set_title(f"{res['model']}: shell modes (no solid reference)", fontsize=9)
    ax.set_xlabel("elastic mode")
    ax.set_ylabel("frequency [Hz]")
    ax.set_xticks(x)
    ax.legend(fontsize=7, loc="upper left")
    if mac:
        ax2 = axes[1]
        m = np.asarray(mac)
        im = ax2.imshow(m, vmin=0, vmax=1, cmap="viridis", origin="upper")
        ax2.set_xticks(range(m.shape[1]), [str(k + 1) for k in range(m.shape[1])])
        ax2.set_yticks(range(m.shape[0]), [str(k + 1) for k in range(m.shape[0])])
        ax2.set_xlabel("solid mode")
        ax2.set_ylabel("shell mode")
        ax2.set_title("MAC (translations at shell nodes)", fontsize=9)
        fig.colorbar(im, ax=ax2, label="MAC")
    return fig
