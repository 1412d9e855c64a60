"""Per-face data: triangulations, UV grids of points, normals and curvature, area samples, wire statistics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepGProp import BRepGProp
from OCP.BRepLProp import BRepLProp_SLProps
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.GeomAbs import GeomAbs_Plane
from OCP.gp import gp_Pnt2d, gp_TrsfForm
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_EDGE, TopAbs_IN, TopAbs_ON, TopAbs_WIRE
from OCP.TopExp import TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS

from midsurf_lib.brep.model import CURVE_TYPES

_TRSF_IDENTITY, _TRSF_TRANSLATION = gp_TrsfForm.gp_Identity, gp_TrsfForm.gp_Translation
def _face_normal_props(props: BRepLProp_SLProps, reversed_: bool):
    if not props.IsNormalDefined():
        return None
    n = props.Normal()
    v = np.array([n.X(), n.Y(), n.Z()])
    return -v if reversed_ else v


@dataclass(frozen=True)
class _FaceMesh:
    """One face's stored triangulation, read once: located nodes, UV nodes, triangles."""

    nodes: np.ndarray  # [V, 3], in the shape's frame (the face location applied)
    uv: np.ndarray | None  # [V, 2], or None without UV nodes
    triangles: np.ndarray  # [T, 3], 0-based, as stored (not re-wound)


def _read_triangulation(face) -> _FaceMesh | None:
    """The face's triangulation as arrays (``None`` when the face has none).

    Nodes are read with one ``Coord()`` call each; the location is applied in NumPy when
    it is the identity or a translation (the same IEEE operations as
    ``gp_Pnt.Transformed``: nothing, or one addition per coordinate) and through OCCT
    otherwise.
    """
    loc = TopLoc_Location()
    tri = BRep_Tool.Triangulation_s(face, loc)
    if tri is None:
        return None
    nn, nt = tri.NbNodes(), tri.NbTriangles()
    trsf = loc.Transformation()
    form = trsf.Form()
    node = tri.Node
    if form == _TRSF_IDENTITY or form == _TRSF_TRANSLATION:
        nodes = np.array([node(k).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 3)
        if form == _TRSF_TRANSLATION:
            nodes = nodes + np.array(trsf.TranslationPart().Coord())
    else:
        nodes = np.array([node(k).Transformed(trsf).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 3)
    uv = None
    if tri.HasUVNodes():
        uvnode = tri.UVNode
        uv = np.array([uvnode(k).Coord() for k in range(1, nn + 1)], dtype=np.float64).reshape(-1, 2)
    triangle = tri.Triangle
    tris = np.array([triangle(k).Get() for k in range(1, nt + 1)], dtype=np.int64).reshape(-1, 3) - 1
    return _FaceMesh(nodes, uv, tris)


def _uv_mask_from_triangulation(mesh: _FaceMesh | None, us, vs):
    """Trimming mask of a UV grid from the face triangulation's UV nodes (vectorised).

    A grid point is inside when it lies in some UV triangle (with a small tolerance), so
    the mask follows the tessellated trimming boundary. ``None`` when the triangulation
    carries no UV nodes. See :func:`_uv_masks_from_triangulations`, which this calls.
    """
    if mesh is None or mesh.uv is None:
        return None
    out = np.zeros((1, len(us), len(vs)), dtype=bool)
    _uv_masks_from_triangulations([(0, us, vs, mesh)], out)
    return out[0]


def _uv_masks_from_triangulations(items, out: np.ndarray) -> None:
    """:func:`_uv_mask_from_triangulation` of many faces in one vectorised pass.

    ``items`` are ``(face id, us, vs, mesh)`` with UV nodes; ``out[face id]`` (bool
    ``[G, G]``) is set. Only (grid point, triangle) combinations where the point lies in
    the triangle's UV box, widened far beyond what the tolerance and rounding can reach
    (see ``margin``), are tested; the test itself is the same arithmetic for every
    combination, so the mask equals the one of testing every grid point against every
    triangle.
    """
    if not items:
        return
    g = len(items[0][1])
    us_t = np.array([it[1] for it in items])  # [F, G]
    vs_t = np.array([it[2] for it in items])
    scale = np.array([max(us[-1] - us[0], vs[-1] - vs[0], 1e-300) for _, us, vs, _ in items])
    tol_f = 1e-9 * scale
    corners, owner = [], []
    for k, (_, _, _, mesh) in enumerate(items):
        corners.append(mesh.uv[mesh.triangles])  # [T, 3, 2]
        owner.append(np.full(len(mesh.triangles), k, dtype=np.int64))
    corners = np.concatenate(corners)
    owner = np.concatenate(owner)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(den) > 1e-300
    a, b, c, v0, v1, den, owner = a[ok], b[ok], c[ok], v0[ok], v1[ok], den[ok], owner[ok]
    tol = tol_f[owner]
    rel = tol / np.abs(den) ** 0.5
    # A point whose barycentric coordinates are all >= -r lies within 2 r w_u (2 r w_v)
    # of the triangle's box along u (v), w_u, w_v being the box's sides. The rounding
    # error of the computed coordinates is below 3 eps |d| |v1| / |den| <= 3 eps
    # sqrt(2) (e + w) w / |den| (e = the grid's diagonal, w = the larger side): below
    # 1e-4 except for needle triangles ((e + w) w > 1e11 |den|), which are tested
    # against the whole grid. The margin, (2 rel + 1e-2) w_u + tol, is far wider.
    lo = np.minimum(np.minimum(a, b), c)
    hi = np.maximum(np.maximum(a, b), c)
    side = hi - lo
    extent = np.hypot(us_t[:, -1] - us_t[:, 0], vs_t[:, -1] - vs_t[:, 0])[owner]
    # grid index ranges of the widened boxes (triangles are grouped by face)
    lo_m = lo - ((2.0 * rel + 1e-2)[:, None] * side + tol[:, None])
    hi_m = hi + ((2.0 * rel + 1e-2)[:, None] * side + tol[:, None])
    i0, i1, j0, j1 = (np.empty(len(owner), dtype=np.int64) for _ in range(4))
    bounds = np.searchsorted(owner, np.arange(len(items) + 1))
    for k in np.flatnonzero(np.diff(bounds)):
        sl = slice(bounds[k], bounds[k + 1])
        i0[sl] = np.searchsorted(us_t[k], lo_m[sl, 0], side="left")
        i1[sl] = np.searchsorted(us_t[k], hi_m[sl, 0], side="right")
        j0[sl] = np.searchsorted(vs_t[k], lo_m[sl, 1], side="left")
        j1[sl] = np.searchsorted(vs_t[k], hi_m[sl, 1], side="right")
    w = side.max(axis=1)
    needle = (extent + w) * w > 1e11 * np.abs(den)
    i0[needle], i1[needle], j0[needle], j1[needle] = 0, g, 0, g
    nb = np.maximum(j1 - j0, 0)
    cnt = np.maximum(i1 - i0, 0) * nb
    flat_out = np.zeros(len(items) * g * g, dtype=bool)
    if cnt.sum():
        r = np.repeat(np.arange(len(cnt)), cnt)
        off = np.arange(cnt.sum()) - (np.cumsum(cnt) - cnt)[r]
        qa = i0[r] + off // nb[r]
        qb = j0[r] + off % nb[r]
        f = owner[r]
        d0 = us_t[f, qa] - a[r, 0]
        d1 = vs_t[f, qb] - a[r, 1]
        l1 = (d0 * v1[r, 1] - d1 * v1[r, 0]) / den[r]
        l2 = (v0[r, 0] * d1 - v0[r, 1] * d0) / den[r]
        rr = rel[r]
        hit = (l1 >= -rr) & (l2 >= -rr) & (l1 + l2 <= 1 + rr)
        flat_out[(f[hit] * g + qa[hit]) * g + qb[hit]] = True
    masks = flat_out.reshape(len(items), g, g)
    for k, (i, _, _, _) in enumerate(items):
        out[i] = masks[k]


def _uv_params(face, g: int):
    """The UV grid of a face: ``g`` values over its parameter bounds in each direction."""
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    return np.linspace(umin, umax, g), np.linspace(vmin, vmax, g)


def _uv_mask_classified(face, us, vs):
    """Trimming mask of a UV grid by OCCT's 2D classifier (faces without UV nodes)."""
    classifier = BRepTopAdaptor_FClass2d(face, 1e-7)
    mask = np.zeros((len(us), len(vs)), dtype=bool)
    for a, u in enumerate(us):
        for b, v in enumerate(vs):
            state = classifier.Perform(gp_Pnt2d(u, v))
            mask[a, b] = state == TopAbs_IN or state == TopAbs_ON
    return mask


def _uv_grid(face, surf: BRepAdaptor_Surface, g: int, reversed_: bool, mesh: _FaceMesh | None = None):
    us, vs = _uv_params(face, g)
    mask = _uv_mask_from_triangulation(mesh, us, vs)
    if mask is None:
        mask = _uv_mask_classified(face, us, vs)
    pts, nrm, gauss, mean = _uv_samples(surf, us, vs, reversed_)
    return pts, nrm, mask, gauss, mean


def _uv_samples(surf: BRepAdaptor_Surface, us, vs, reversed_: bool):
    """Points, outward normals, Gaussian and mean curvature on the UV grid ``us x vs``."""
    g = len(us)
    gauss = np.zeros((g, g))
    mean = np.zeros((g, g))
    if surf.GetType() == GeomAbs_Plane:
        ax = surf.Plane().Position()
        o, x, y = (np.array([d.X(), d.Y(), d.Z()]) for d in (ax.Location(), ax.XDirection(), ax.YDirection()))
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        pts = o + uu[..., None] * x + vv[..., None] * y
        n = np.cross(x, y)
        n = -n if reversed_ else n
        return pts, np.broadcast_to(n, (g, g, 3)).copy(), gauss, mean
    # One BRepLProp_SLProps evaluation per grid point; the values are gathered in lists
    # and converted once (the per-point NumPy work used to cost more than OCCT's).
    props = BRepLProp_SLProps(surf, 2, 1e-9)
    set_params, value, normal_defined, normal = props.SetParameters, props.Value, props.IsNormalDefined, props.Normal
    curv_defined, gaussian, mean_curv = props.IsCurvatureDefined, props.GaussianCurvature, props.MeanCurvature
    sign = -1.0 if reversed_ else 1.0
    pts, nrm, kh = [], [], []
    zero3, zero2 = (0.0, 0.0, 0.0), (0.0, 0.0)
    for u in us:
        for v in vs:
            set_params(u, v)
            pts.append(value().Coord())
            if normal_defined():
                n = normal().Coord()
                nrm.append((-n[0], -n[1], -n[2]) if reversed_ else n)
            else:
                nrm.append(zero3)
            # OCCT's mean curvature is signed w.r.t. the surface normal; flip with it.
            kh.append((gaussian(), sign * mean_curv()) if curv_defined() else zero2)
    kh = np.array(kh, dtype=np.float64).reshape(g, g, 2)
    pts = np.array(pts, dtype=np.float64).reshape(g, g, 3)
    nrm = np.array(nrm, dtype=np.float64).reshape(g, g, 3)
    return pts, nrm, kh[..., 0].copy(), kh[..., 1].copy()


def _triangulate_face(mesh: _FaceMesh | None, reversed_: bool):
    if mesh is None:
        return None, None
    tris = mesh.triangles[:, [0, 2, 1]] if reversed_ else mesh.triangles.copy()
    return mesh.nodes, tris


def _wire_stats(face, emap=None, lengths: dict | None = None):
    outer = BRepTools.OuterWire_s(face)
    types = np.zeros(len(CURVE_TYPES), dtype=np.int64)
    n_outer = 0
    outer_len = 0.0
    n_inner_loops = 0
    n_inner_edges = 0
    inner_len = 0.0
    exp = TopExp_Explorer(face, TopAbs_WIRE)
    while exp.More():
        wire = TopoDS.Wire_s(exp.Current())
        is_outer = (not outer.IsNull()) and wire.IsSame(outer)
        if not is_outer:
            n_inner_loops += 1
        eexp = TopExp_Explorer(wire, TopAbs_EDGE)
        while eexp.More():
            edge = TopoDS.Edge_s(eexp.Current())
            eexp.Next()
            if BRep_Tool.Degenerated_s(edge):
                continue
            length = _edge_length(edge) if emap is None else _cached_edge_length(edge, emap, lengths)
            if is_outer:
                n_outer += 1
                outer_len += length
                ctype = int(BRepAdaptor_Curve(edge).GetType())
                types[min(ctype, len(CURVE_TYPES) - 1)] += 1
            else:
                n_inner_edges += 1
                inner_len += length
        exp.Next()
    return types, n_outer, outer_len, n_inner_loops, n_inner_edges, inner_len


def _edge_length(edge) -> float:
    props = GProp_GProps()
    BRepGProp.LinearProperties_s(edge, props)
    return float(props.Mass())


def _cached_edge_length(edge, emap, lengths: dict) -> float:
    """:func:`_edge_length`, computed once per edge of ``emap`` (the length does not
    depend on the orientation the edge is met with)."""
    k = emap.FindIndex(edge)
    length = lengths.get(k)
    if length is None:
        length = lengths[k] = _edge_length(edge)
    return length


def _area_samples_all(verts, tris, counts, n, rng):
    """:func:`_area_samples` of every face in turn, with the geometry vectorised over faces.

    ``verts``/``tris`` hold the triangles of all faces, face after face (``counts`` per
    face). The random draws are made face by face in the same order and the arithmetic is
    row-wise, so the samples are those of calling :func:`_area_samples` on each face.
    """
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cross = np.cross(b - a, c - a)
    dbl_area = np.linalg.norm(cross, axis=1)
    normals = cross / np.maximum(dbl_area[:, None], 1e-300)
    nf = len(counts)
    starts = np.cumsum(counts) - counts
    pick = np.zeros((nf, n), dtype=np.int64)
    r1 = np.zeros((nf, n))
    r2 = np.zeros((nf, n))
    drawn = np.zeros(nf, dtype=bool)
    for i in range(nf):
        st, ct = int(starts[i]), int(counts[i])
        w = dbl_area[st : st + ct]
        total = w.sum()
        if ct == 0 or total <= 0:
            continue  # zero samples and no draws, as in _area_samples
        pick[i] = st + rng.choice(ct, size=n, p=w / total)
        r1[i] = np.sqrt(rng.random(n))
        r2[i] = rng.random(n)
        drawn[i] = True
    pts = np.zeros((nf, n, 3))
    nrm = np.zeros((nf, n, 3))
    k, q1, q2 = pick[drawn], r1[drawn][..., None], r2[drawn][..., None]
    pts[drawn] = (1 - q1) * a[k] + q1 * (1 - q2) * b[k] + q1 * q2 * c[k]
    nrm[drawn] = normals[k]
    return pts, nrm


def _area_samples(verts, tris, n, rng):
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cross = np.cross(b - a, c - a)
    dbl_area = np.linalg.norm(cross, axis=1)
    if len(tris) == 0 or dbl_area.sum() <= 0:
        return np.zeros((n, 3)), np.zeros((n, 3))
    normals = cross / np.maximum(dbl_area[:, None], 1e-300)
    k = rng.choice(len(tris), size=n, p=dbl_area / dbl_area.sum())
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    pts = (1 - r1) * a[k] + r1 * (1 - r2) * b[k] + r1 * r2 * c[k]
    return pts, normals[k]
