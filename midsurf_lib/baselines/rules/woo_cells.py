"""OCCT cell splitting for the Woo-style divide-and-conquer baseline.

Woo et al. (2014) decompose a thin-walled solid into simple volumes by cutting it at
its concave edges and pair faces inside each volume under a constant-thickness
assumption. This module does the B-Rep part of that, in one shot rather than
recursively:

1. *Tools*: every face that meets another face at a concave edge
   (``Model.adj_convexity == -1``) is extended: a plane becomes a square of half size
   ``tool_size * L`` centred on the solid's box centre; another surface keeps its full
   period in periodic directions and gets ``tool_size * L`` more parameter range in the
   others (clipped to the surface's own bounds; the face itself when that fails).
2. *Split*: ``BRepAlgoAPI_Splitter`` cuts the solid by all tools; each solid of the
   result is a cell.
3. *Map back*: a cell face is a piece of original face ``i`` when the splitter's history
   says so (``Modified`` / unmodified), else when its centroid lies on face ``i``
   (distance below ``1e-6 L``); faces cut by the tools map to ``-1``.
4. *Pair* (:func:`pair_cells`): in each cell, two original faces pair when the exact
   distance (``BRepExtrema_DistShapeShape``) between their pieces in the cell is within
   ``tol * t`` of the thickness ``t`` (one call per face pair and cell, on the
   compound of each face's pieces there).

Every problem (splitter not done, no cell, too many tools or cells, time limit) is
raised as :class:`WooFailure`, which the pipeline turns into ``failed=True``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from OCP.Bnd import Bnd_Box
from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex
from OCP.BRepExtrema import BRepExtrema_DistShapeShape
from OCP.BRepGProp import BRepGProp
from OCP.BRepTools import BRepTools
from OCP.ElSLib import ElSLib
from OCP.GeomAbs import GeomAbs_Plane
from OCP.GeomAdaptor import GeomAdaptor_Surface
from OCP.gp import gp_Pnt
from OCP.GProp import GProp_GProps
from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Compound
from OCP.TopTools import TopTools_IndexedMapOfShape, TopTools_ListOfShape

from midsurf_lib.brep import face_map
from midsurf_lib.errors import MidSurfError

__all__ = ["Cells", "WooFailure", "pair_cells", "split_cells", "tool_faces"]


class WooFailure(MidSurfError):
    """The divide-and-conquer split failed or exploded (recorded, not raised, by ``run_woo``)."""


@dataclass(frozen=True, eq=False)
class Cells:
    """Cells of a split solid.

    Attributes
    ----------
    cells : list of list of (TopoDS_Face, int, bool)
        Per cell, its faces, the original face id each is a piece of (-1: cut face) and
        whether the piece is the whole, unsplit original face.
    n_tools : int
    n_skipped : int
        Faces at concave edges that gave no tool (surface not extendable).
    seconds : float
        Splitter wall time.
    diag : float
    """

    cells: list
    n_tools: int
    n_skipped: int
    seconds: float
    diag: float


def _extended_face(face, centre: np.ndarray, half: float):
    """The face's surface extended as a splitting tool (see the module docstring).

    None when the surface cannot be extended beyond the face (a B-spline patch that
    fills its own parameter domain): the face itself would cut nothing.
    """
    surf = BRepAdaptor_Surface(face)
    if surf.GetType() == GeomAbs_Plane:
        pln = surf.Plane()
        u, v = ElSLib.Parameters_s(pln, gp_Pnt(*map(float, centre)))
        return BRepBuilderAPI_MakeFace(
            pln, u - half, u + half, v - half, v + half
        ).Face()
    geom = BRep_Tool.Surface_s(face)
    ga = GeomAdaptor_Surface(geom)
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)

    def extend(lo, hi, first, last, periodic, period):
        if periodic:
            return first, first + period
        return max(lo - half, first), min(hi + half, last)

    u0, u1 = extend(
        umin,
        umax,
        ga.FirstUParameter(),
        ga.LastUParameter(),
        ga.IsUPeriodic(),
        ga.UPeriod() if ga.IsUPeriodic() else 0.0,
    )
    v0, v1 = extend(
        vmin,
        vmax,
        ga.FirstVParameter(),
        ga.LastVParameter(),
        ga.IsVPeriodic(),
        ga.VPeriod() if ga.IsVPeriodic() else 0.0,
    )
    span = max(umax - umin, vmax - vmin, 1e-12)
    if max(umin - u0, u1 - umax, vmin - v0, v1 - vmax) <= 1e-6 * span:
        return None
    try:
        mk = BRepBuilderAPI_MakeFace(geom, u0, u1, v0, v1, 1e-7)
    except Exception:  # noqa: BLE001 - OCCT raises Standard_Failure subclasses
        return None  # the surface cannot be extended: no tool
    return mk.Face() if mk.IsDone() else None


def tool_faces(model, tool_size: float = 1.0) -> tuple[list, list[int], list[int]]:
    """Splitting tools of a model.

    Returns
    -------
    tools : list of TopoDS_Face
        Extended surfaces of the faces at concave edges.
    ids : list of int
        The face each tool extends.
    skipped : list of int
        Faces at concave edges whose surface could not be extended (no tool).
    """
    conc = np.asarray(model.adj_edges)[np.asarray(model.adj_convexity) == -1]
    fmap = face_map(model.shape)
    centre = np.asarray(model.bounds).mean(axis=0)
    half = tool_size * float(model.diag)
    tools, ids, skipped = [], [], []
    for i in sorted({int(f) for f in conc.ravel()}):
        tool = _extended_face(TopoDS.Face_s(fmap.FindKey(i + 1)), centre, half)
        if tool is None:
            skipped.append(i)
        else:
            tools.append(tool)
            ids.append(i)
    return tools, ids, skipped


def _centroid(face) -> gp_Pnt:
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(face, props)
    return props.CentreOfMass()


def _box(shape) -> Bnd_Box:
    b = Bnd_Box()
    BRepBndLib.Add_s(shape, b, True)
    return b


def split_cells(model, config, deadline: float | None = None) -> Cells:
    """Split ``model.shape`` at its concave edges into cells (see the module docstring).

    Parameters
    ----------
    model : Model
    config : WooConfig
        Uses ``tool_size``, ``max_tools``, ``max_cells`` and ``fuzzy``.
    deadline : float, optional
        ``time.perf_counter()`` value after which the split counts as failed.

    Raises
    ------
    WooFailure
    """
    fmap = face_map(model.shape)
    n = fmap.Extent()
    originals = [TopoDS.Face_s(fmap.FindKey(i + 1)) for i in range(n)]
    t0 = time.perf_counter()
    try:
        tools, _, skipped = tool_faces(model, config.tool_size)
    except Exception as exc:  # noqa: BLE001
        raise WooFailure(
            f"{model.name}: building the splitting tools failed ({exc})"
        ) from None
    if len(tools) > config.max_tools:
        raise WooFailure(
            f"{model.name}: {len(tools)} faces at concave edges exceed max_tools={config.max_tools} (split would explode)"
        )
    if not tools:
        return Cells(
            cells=[[(f, i, True) for i, f in enumerate(originals)]],
            n_tools=0,
            n_skipped=len(skipped),
            seconds=0.0,
            diag=float(model.diag),
        )
    args = TopTools_ListOfShape()
    args.Append(model.shape)
    tl = TopTools_ListOfShape()
    for f in tools:
        tl.Append(f)
    sp = BRepAlgoAPI_Splitter()
    sp.SetArguments(args)
    sp.SetTools(tl)
    sp.SetRunParallel(False)
    if config.fuzzy > 0:
        sp.SetFuzzyValue(config.fuzzy * float(model.diag))
    try:
        sp.Build()
        ok = sp.IsDone()
    except Exception as exc:  # noqa: BLE001
        raise WooFailure(
            f"{model.name}: OCCT splitter crashed ({type(exc).__name__}: {exc})"
        ) from None
    seconds = time.perf_counter() - t0
    if not ok:
        raise WooFailure(f"{model.name}: OCCT splitter did not finish")
    if deadline is not None and time.perf_counter() > deadline:
        raise WooFailure(
            f"{model.name}: time limit exceeded during the split ({seconds:.1f} s)"
        )
    result = sp.Shape()

    pieces = TopTools_IndexedMapOfShape()
    owner: list[int] = []
    for i, f in enumerate(originals):
        mod = sp.Modified(f)
        if mod.Size() == 0:
            if sp.IsDeleted(f):
                continue
            items = [f]
        else:
            items = list(mod)
        for p in items:
            k = pieces.Add(p)
            if k > len(owner):
                owner.append(i)
    boxes = [_box(f) for f in originals]
    tol = 1e-6 * float(model.diag)

    def locate(face) -> int:
        k = pieces.FindIndex(face)
        if k > 0:
            return owner[k - 1]
        c = _centroid(face)
        v = BRepBuilderAPI_MakeVertex(c).Vertex()
        for i, f in enumerate(originals):
            if boxes[i].IsOut(c):
                continue
            ext = BRepExtrema_DistShapeShape(v, f)
            if ext.IsDone() and ext.Value() <= tol:
                return i
        return -1

    cells = []
    exp = TopExp_Explorer(result, TopAbs_SOLID)
    while exp.More():
        if len(cells) >= config.max_cells:
            raise WooFailure(
                f"{model.name}: the split exploded into more than max_cells={config.max_cells} cells"
            )
        solid = exp.Current()
        exp.Next()
        cell = []
        fexp = TopExp_Explorer(solid, TopAbs_FACE)
        while fexp.More():
            face = TopoDS.Face_s(fexp.Current())
            fexp.Next()
            i = locate(face)
            cell.append((face, i, i >= 0 and face.IsSame(originals[i])))
        cells.append(cell)
        if deadline is not None and time.perf_counter() > deadline:
            raise WooFailure(f"{model.name}: time limit exceeded while mapping cells")
    if not cells:
        raise WooFailure(f"{model.name}: the splitter returned no cell")
    return Cells(
        cells=cells,
        n_tools=len(tools),
        n_skipped=len(skipped),
        seconds=seconds,
        diag=float(model.diag),
    )


def pair_cells(
    cells: Cells,
    t: float,
    tol: float,
    allowed: np.ndarray,
    face_dist: np.ndarray | None = None,
    deadline: float | None = None,
) -> dict:
    """Pairs of original faces whose pieces oppose at thickness ``t`` within one cell.

    Parameters
    ----------
    cells : Cells
    t : float
        Constant wall thickness (mm).
    tol : float
        Relative tolerance on ``t``.
    allowed : bool [N, N]
        Face pairs worth testing (antiparallel normals, face distance not above the band).
    face_dist : float [N, N], optional
        Face distances to use for two *unsplit* faces instead of an exact extrema call
        (the feature bundle's ``min_dist``); pieces of split faces always get the exact one.
    deadline : float, optional

    Returns
    -------
    dict
        ``(i, j) -> piece distance`` with ``i < j``.
    """
    found: dict = {}
    lo, hi = t * (1.0 - tol), t * (1.0 + tol)
    builder = BRep_Builder()
    for cell in cells.cells:
        by_face: dict[int, list] = {}
        for f, i, whole in cell:
            if i >= 0:
                by_face.setdefault(i, []).append((f, whole))
        ids = sorted(by_face)
        shapes: dict[int, object] = {}
        boxes: dict[int, Bnd_Box] = {}
        for i in ids:
            items = by_face[i]
            if len(items) == 1:
                shapes[i] = items[0][0]
            else:  # all pieces of one original face in this cell, as one compound
                comp = TopoDS_Compound()
                builder.MakeCompound(comp)
                for f, _ in items:
                    builder.Add(comp, f)
                shapes[i] = comp
            boxes[i] = _box(shapes[i])
        for a, i in enumerate(ids):
            for j in ids[a + 1 :]:
                if not allowed[i, j] or boxes[i].Distance(boxes[j]) > hi:
                    continue
                if deadline is not None and time.perf_counter() > deadline:
                    raise WooFailure("time limit exceeded while pairing cells")
                whole = (
                    len(by_face[i]) == 1
                    and by_face[i][0][1]
                    and len(by_face[j]) == 1
                    and by_face[j][0][1]
                )
                if face_dist is not None and whole:
                    dist = float(face_dist[i, j])
                else:
                    ext = BRepExtrema_DistShapeShape(shapes[i], shapes[j])
                    if not ext.IsDone():
                        continue
                    dist = float(ext.Value())
                if lo <= dist <= hi:
                    key = (i, j)
                    found[key] = min(dist, found.get(key, np.inf))
    return found
