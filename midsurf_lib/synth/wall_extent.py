"""The convention's thinness and backing rules (R1) applied to construction labels.

Construction tags say which faces bound a designed wall; the wall convention
(``docs/convention.md``, rule R1) also asks that

* **thinness**: the wall's thickness ``t`` be at most the width ``w = 2 A / P`` of the
  wall's skin on its narrower side, where the skin of a side is the union of the faces
  on that side that are joined to it by edges and face the other side at the same
  thickness (within 10 %), edges shared inside the union left out of ``P``. The two
  sides grow together: a relation ``(c, d)`` of the pair's thickness joins the wall when
  ``c`` is joined to one side and ``d`` to the other (a bend and its two flanges, the
  strips of a rounded corner and the walls beside them, every piece of a split skin);
  a rib's sides never join the plate it stands on (only one of them touches a skin of
  the plate, the other skin of the plate is far away);
* **backing**: at least one face that the other covers over a fifth of its area be
  backed at the pair's thickness over at least half its area (by this partner and its
  other partners of that thickness).

A rib lower than it is thick, a boss ring shorter than its wall: the generator builds
them with the tags of a wall, and :func:`apply_extent_rule` takes their labels away, so
the construction labels say what the convention says. The partners are the relations
of the construction; besides sharing an edge, two faces that carry the same
construction tag ``(wall, side)`` are joined (rule R7: the floor of a blind bore inside a
boss is part of the plate's skin; R3: a skin split into pieces is one skin).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepGProp import BRepGProp
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS

from midsurf_lib.brep.adjacency import _edge_map
from midsurf_lib.synth.labels import LATERAL, LabelResult, TaggedShape, WallBook

__all__ = ["ExtentConfig", "relation_checks", "apply_extent_rule", "lateral_faces"]


@dataclass(frozen=True)
class ExtentConfig:
    """Settings of the convention's R1 tests on construction labels.

    Attributes
    ----------
    ratio : float
        Thinness: a relation is kept when ``t <= ratio * w`` (the convention: 1).
    gauge_tol : float
        Relative thickness difference up to which faces count as the same wall.
    min_cover : float
        A face covers itself when at least this share of its ray samples reaches the
        partner (the ray test's threshold).
    full_backing : float
        Backing: a covering face must be backed over this share by its partners of the
        pair's thickness.
    """

    ratio: float = 1.0
    gauge_tol: float = 0.1
    min_cover: float = 0.2
    full_backing: float = 0.5


def _face_measures(ts: TaggedShape, faces, emap) -> tuple[dict, dict]:
    """Area of each face and its boundary edges ``{edge index: length}``.

    Seams (an edge the face meets twice) and degenerate edges are not boundary.
    """
    area, edges = {}, {}
    for i in faces:
        f = ts.face(i)
        gp = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, gp)
        area[i] = abs(float(gp.Mass()))
        seen: dict[int, int] = {}
        exp = TopExp_Explorer(f, TopAbs_EDGE)
        while exp.More():
            e = TopoDS.Edge_s(exp.Current())
            exp.Next()
            if not BRep_Tool.Degenerated_s(e):
                k = emap.FindIndex(e)
                seen[k] = seen.get(k, 0) + 1
        edges[i] = {
            k: float(GCPnts_AbscissaPoint.Length_s(BRepAdaptor_Curve(TopoDS.Edge_s(emap.FindKey(k)))))
            for k, count in seen.items()
            if count == 1 and not BRep_Tool.IsClosed_s(TopoDS.Edge_s(emap.FindKey(k)), f)
        }
    return area, edges


def _width(faces: set, area: dict, edges: dict) -> float:
    """``2 A / P`` of a face set (edges shared inside the set leave ``P``)."""
    a = sum(area[f] for f in faces)
    count: dict[int, int] = {}
    length: dict[int, float] = {}
    for f in faces:
        for k, ln in edges[f].items():
            count[k] = count.get(k, 0) + 1
            length[k] = ln
    p = sum(ln for k, ln in length.items() if count[k] == 1)
    return 2.0 * a / max(p, 1e-12)


def relation_checks(ts: TaggedShape, book: WallBook, res: LabelResult, cfg: ExtentConfig = ExtentConfig()) -> list[dict]:
    """The R1 measures of every relation of ``res``, in its order.

    Returns
    -------
    list of dict
        ``thickness`` (the wall's nominal), ``extent`` (``w`` of the narrower side),
        ``sides`` (the two grown face sets), ``backing`` (largest backed share of a
        covering face) and ``ok`` (both tests pass).
    """
    rel = [tuple(map(int, r)) for r in res.relations]
    if not rel:
        return []
    t_rel = [book[int(w)].nominal for w in res.walls]
    faces = sorted({f for r in rel for f in r})
    emap = _edge_map(ts.shape)
    area, edges = _face_measures(ts, faces, emap)
    # neighbours among labelled faces: a shared edge, or the same construction tag
    owner: dict[int, list[int]] = {}
    for f in faces:
        for k in edges[f]:
            owner.setdefault(k, []).append(f)
    nb: dict[int, set] = {f: set() for f in faces}
    for fs in owner.values():
        for a in fs:
            nb[a].update(g for g in fs if g != a)
    by_tag: dict[tuple, list[int]] = {}
    for f in faces:
        for tag in ts.tags[f]:
            if tag[1] != LATERAL:
                by_tag.setdefault(tag, []).append(f)
    for members in by_tag.values():
        for a in members:
            nb[a].update(g for g in members if g != a)
    partners: dict[int, list[tuple[int, float, float]]] = {f: [] for f in faces}  # (partner, t, score of f)
    for (a, b), t, (s_ab, s_ba) in zip(rel, t_rel, res.scores):
        partners[a].append((b, t, float(s_ab)))
        partners[b].append((a, t, float(s_ba)))

    def same(t1, t2):
        return abs(t1 - t2) <= cfg.gauge_tol * max(t1, t2)

    out = []
    for (a, b), t, (s_ab, s_ba) in zip(rel, t_rel, res.scores):
        side_a, side_b = {a}, {b}
        grown = True
        while grown:
            grown = False
            near_a = side_a.union(*(nb[f] for f in side_a))
            near_b = side_b.union(*(nb[f] for f in side_b))
            for (c, d), t2 in zip(rel, t_rel):
                if not same(t2, t) or ({c, d} <= side_a | side_b):
                    continue
                for x, y in ((c, d), (d, c)):  # x joins side A and y side B
                    if x in near_a and y in near_b and x not in side_b and y not in side_a:
                        side_a.add(x)
                        side_b.add(y)
                        grown = True
                        break
        extent = min(_width(side_a, area, edges), _width(side_b, area, edges))
        covering = [f for f, s in ((a, s_ab), (b, s_ba)) if s >= cfg.min_cover]
        backing = max((sum(s for _, t2, s in partners[f] if same(t2, t)) for f in covering), default=0.0)
        out.append({
            "thickness": float(t),
            "extent": float(extent),
            "sides": (tuple(sorted(side_a)), tuple(sorted(side_b))),
            "backing": float(backing),
            "ok": bool(t <= cfg.ratio * extent and backing >= cfg.full_backing),
        })
    return out


def apply_extent_rule(ts: TaggedShape, book: WallBook, res: LabelResult, cfg: ExtentConfig = ExtentConfig()) -> tuple[LabelResult, list[dict]]:
    """Keep the relations that pass R1 (:func:`relation_checks`); recompute the lateral faces.

    Returns the kept labels (``lateral`` = :func:`lateral_faces`) and one record per
    dropped relation: ``{"pair", "wall", "thickness", "extent", "backing"}``.
    """
    checks = relation_checks(ts, book, res, cfg)
    keep = np.array([c["ok"] for c in checks], dtype=bool)
    dropped = [
        {"pair": [int(x) for x in res.relations[k]], "wall": int(res.walls[k]), "thickness": c["thickness"],
         "extent": round(c["extent"], 6), "backing": round(c["backing"], 6)}
        for k, c in enumerate(checks) if not c["ok"]
    ]
    kept = res
    if len(keep) and not keep.all():
        kept = replace(res, relations=res.relations[keep], walls=res.walls[keep], thickness=res.thickness[keep],
                       max_angle=res.max_angle[keep], scores=res.scores[keep])
    return replace(kept, lateral=lateral_faces(ts, kept)), dropped


def lateral_faces(ts: TaggedShape, res: LabelResult) -> tuple:
    """Faces that bound no labelled wall: tagged lateral, or sided only on walls without a relation.

    A round below the wall thickness (its wall has one side only), a stub that failed R1:
    lateral. A skin face of a wall that has relations but fails the ray test itself (a
    fragment across a junction) is not: it stays unlabelled, as in ``synth-2``.
    """
    used = {int(w) for w in res.walls}
    paired = {int(f) for f in res.relations.ravel()}
    return tuple(i for i, tags in enumerate(ts.tags) if i not in paired and all(s == LATERAL or w not in used for w, s in tags))
