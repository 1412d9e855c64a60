"""Face adjacency: the shared edges of each face pair with their length, convexity and dihedral angle."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Curve2d, BRepAdaptor_Surface
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.GeomAbs import GeomAbs_Plane
from OCP.TopAbs import TopAbs_EDGE, TopAbs_REVERSED
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopoDS import TopoDS
from OCP.TopTools import TopTools_IndexedMapOfShape

from midsurf_lib.brep.sampling import _cached_edge_length, _face_normal_props

__all__ = ["edge_convexity"]


class _FaceCache:
    """Per-face adaptors and per-edge data reused by the convexity evaluation."""

    def __init__(self, fmap, emap):
        self.faces = [TopoDS.Face_s(fmap.FindKey(i + 1)) for i in range(fmap.Extent())]
        self.surfaces = [BRepAdaptor_Surface(f) for f in self.faces]
        self.planar = [s.GetType() == GeomAbs_Plane for s in self.surfaces]
        self.reversed = [f.Orientation() == TopAbs_REVERSED for f in self.faces]
        # orientation of each edge inside each face (edge index from emap)
        self.edge_sign: dict[tuple[int, int], float] = {}
        #: edge index -> ids of the faces using it (a seam edge lists its face twice)
        self.edge_faces: dict[int, list[int]] = {}
        for i, f in enumerate(self.faces):
            exp = TopExp_Explorer(f, TopAbs_EDGE)
            while exp.More():
                e = exp.Current()
                k = emap.FindIndex(e)
                self.edge_sign.setdefault((i, k), -1.0 if e.Orientation() == TopAbs_REVERSED else 1.0)
                self.edge_faces.setdefault(k, []).append(i)
                exp.Next()

    def curve2d(self, i: int, edge):
        """The pcurve adaptor of ``edge`` on face ``i`` (``None`` without a pcurve)."""
        try:
            return BRepAdaptor_Curve2d(edge, self.faces[i])
        except Exception:  # no pcurve on this face
            return None

    def normal(self, i: int, edge, t: float, curve2d: Any = False):
        """Outward normal of face ``i`` at parameter ``t`` of ``edge`` (via its pcurve).

        ``curve2d``: the edge's :meth:`curve2d` on face ``i``, when the caller has it.
        """
        try:
            c2d = BRepAdaptor_Curve2d(edge, self.faces[i]) if curve2d is False else curve2d
            if c2d is None:
                return None
            uv = c2d.Value(t)
        except Exception:  # no pcurve on this face
            return None
        props = BRepLProp_SLProps(self.surfaces[i], uv.X(), uv.Y(), 1, 1e-9)
        return _face_normal_props(props, self.reversed[i])


def edge_convexity(cache: _FaceCache, edge, k: int, i: int, j: int, smooth_angle_deg: float = 1.0) -> tuple[int, float]:
    """Convexity code and dihedral angle (between outward normals) of edge ``k`` of faces i, j.

    Evaluated at the middle of the edge, and also at its quarter points unless both faces
    are planar; the code is the majority vote and the angle the mean (see the module
    docstring for the convention).
    """
    curve = BRepAdaptor_Curve(edge)
    t0, t1 = curve.FirstParameter(), curve.LastParameter()
    sign = cache.edge_sign.get((i, k), 1.0)
    fracs = (0.5,) if (cache.planar[i] and cache.planar[j]) else (0.25, 0.5, 0.75)
    votes, angles = [], []
    c1, c2 = cache.curve2d(i, edge), cache.curve2d(j, edge)
    for frac in fracs:
        t = t0 + frac * (t1 - t0)
        n1 = cache.normal(i, edge, t, c1)
        n2 = cache.normal(j, edge, t, c2)
        if n1 is None or n2 is None:
            continue
        d = curve.DN(t, 1)
        tan = sign * np.array([d.X(), d.Y(), d.Z()])
        ang = math.acos(float(np.clip(n1 @ n2, -1.0, 1.0)))
        angles.append(ang)
        if math.degrees(ang) < smooth_angle_deg:
            votes.append(0)
        else:
            c = n1[1] * n2[2] - n1[2] * n2[1], n1[2] * n2[0] - n1[0] * n2[2], n1[0] * n2[1] - n1[1] * n2[0]
            votes.append(1 if c[0] * tan[0] + c[1] * tan[1] + c[2] * tan[2] > 0 else -1)
    if not votes:
        return 0, 0.0
    # majority vote, ties to the smaller code; mean angle summed left to right (the same
    # values as np.unique + argmax and np.mean of at most 3 values, without their cost;
    # not sum(), which compensates rounding from Python 3.12 on)
    total = 0.0
    for ang in angles:
        total += ang
    return max(sorted(set(votes)), key=votes.count), total / len(angles)


def _edge_map(shape) -> TopTools_IndexedMapOfShape:
    emap = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, emap)
    return emap


def _adjacency(shape, fmap, smooth_angle_deg: float, emap=None, lengths: dict | None = None):
    emap = _edge_map(shape) if emap is None else emap
    lengths = {} if lengths is None else lengths
    cache = _FaceCache(fmap, emap)
    n = fmap.Extent()
    self_adj = np.zeros(n, dtype=bool)
    acc: dict[tuple[int, int], list] = {}
    for k in range(1, emap.Extent() + 1):
        edge = TopoDS.Edge_s(emap.FindKey(k))
        if BRep_Tool.Degenerated_s(edge):
            continue
        ids = cache.edge_faces.get(k, [])
        keys = sorted(set(ids))
        for i in keys:
            if ids.count(i) > 1:  # seam edge: the face meets itself
                self_adj[i] = True
        if len(keys) < 2:
            continue
        length = _cached_edge_length(edge, emap, lengths)
        for a in range(len(keys)):
            for b in range(a + 1, len(keys)):
                i, j = keys[a], keys[b]
                code, ang = edge_convexity(cache, edge, k, i, j, smooth_angle_deg)
                acc.setdefault((i, j), []).append((code, ang, length))
    pairs = sorted(acc)
    edges = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    conv = np.zeros(len(pairs), dtype=np.int64)
    dihedral = np.zeros(len(pairs))
    total_len = np.zeros(len(pairs))
    for r, key in enumerate(pairs):
        conv[r], dihedral[r], total_len[r] = _merge_edges(acc[key])
    return edges, conv, dihedral, total_len, self_adj


def _merge_edges(recs: list) -> tuple[int, float, float]:
    """Convexity (length-weighted majority, ties to the larger code), length-weighted mean
    dihedral and total length of the ``(code, angle, length)`` records of one face pair.

    Fewer than 8 records (nearly always) are summed left to right in Python, which is
    what NumPy's sums do below 8 elements, so both branches give the same values.
    """
    if len(recs) < 8:
        score = {-1: 0.0, 0: 0.0, 1: 0.0}
        num = den = 0.0
        for code, ang, length in recs:
            w = max(length, 1e-12)
            score[code] += w
            num += ang * w
            den += w
        return max(score, key=lambda c: (score[c], c)), num / den, den
    w = np.array([max(rec[2], 1e-12) for rec in recs])
    codes = np.array([rec[0] for rec in recs])
    score = {c: w[codes == c].sum() for c in (-1, 0, 1)}
    code = max(score, key=lambda c: (score[c], c))
    return code, float(np.average([rec[1] for rec in recs], weights=w)), float(w.sum())
