"""Construction labels: face tags, history propagation and the ray test.

Every face of every primitive a generator makes is tagged when it is made with a set of
:data:`Tag` values ``(wall, side)``: ``wall`` is an id from a :class:`WallBook` (which
stores the wall's designed thickness) and ``side`` is ``+1`` or ``-1`` for the two
skins of the wall, or ``0`` for a *lateral* face (rim, end cap, hole wall, thick block),
which never takes part in a support relation. Operations run through OCCT builders that
keep history (``BRepAlgoAPI_Fuse/Cut`` with ``SimplifyResult``, ``BRepOffsetAPI_MakeThickSolid``,
``BRepFilletAPI_MakeFillet``, ``BRepAlgoAPI_Splitter``); after each one the tags are
carried to the result faces with :func:`propagate`:

* a face that is unchanged keeps its tags; split pieces (``Modified``) inherit them;
* faces merged by ``SimplifyResult`` carry the union of their origins' tags;
* deleted faces vanish; a result face that ends up with no tag is an error.

The label rule (:func:`label_part`): two final faces ``i, j`` are a support relation
when they carry the same wall with opposite sides *and* the ray test confirms that their
regions directly oppose at the designed thickness: from an ``n x n`` grid of points
inside face ``i`` a ray is cast along the inward normal; a sample *supports* ``j`` when
its first hit is face ``j`` at a distance within the wall's designed range and the two
normals are antiparallel (within the wall's designed angle). With ``s_ij`` the fraction
of supporting samples of ``i``, the pair is kept when ``max(s_ij, s_ji) >= min_score``.
The ray test never invents a pair: it only removes same-wall candidates whose regions
do not face each other (junction fragments, offset cells of an m-to-n split).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut, BRepAlgoAPI_Fuse, BRepAlgoAPI_Splitter
from OCP.BRepFilletAPI import BRepFilletAPI_MakeFillet
from OCP.BRepOffset import BRepOffset_Skin
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakeThickSolid
from OCP.BRepTools import BRepTools
from OCP.BRepTopAdaptor import BRepTopAdaptor_FClass2d
from OCP.GeomAbs import GeomAbs_Arc
from OCP.gp import gp_Dir, gp_Lin, gp_Pnt, gp_Pnt2d, gp_Vec
from OCP.IntCurvesFace import IntCurvesFace_ShapeIntersector
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_REVERSED, TopAbs_SOLID
from OCP.TopExp import TopExp
from OCP.TopoDS import TopoDS, TopoDS_Shape
from OCP.TopTools import TopTools_IndexedMapOfShape, TopTools_ListOfShape

from midsurf_lib.brep import face_map
from midsurf_lib.errors import MidSurfError

__all__ = [
    "PLUS",
    "MINUS",
    "LATERAL",
    "LATERAL_TAG",
    "Wall",
    "WallBook",
    "TaggedShape",
    "propagate",
    "fuse",
    "cut",
    "shell",
    "fillet",
    "split_faces",
    "RayConfig",
    "FaceRays",
    "cast_face_rays",
    "pair_score",
    "LabelResult",
    "label_part",
]

PLUS, MINUS, LATERAL = 1, -1, 0
#: The tag of a lateral face (wall id -1, side 0).
LATERAL_TAG = (-1, LATERAL)
#: Gap tolerance of the boolean builders (mm).
BOOLEAN_FUZZY = 0.0
#: Tolerance used by ``SimplifyResult`` when it unifies same-domain faces.
SIMPLIFY_ANGULAR_TOL = 1e-6
#: Offset tolerance of ``MakeThickSolidByJoin``.
OFFSET_TOL = 1e-4


@dataclass(frozen=True)
class Wall:
    """One designed wall: the range of its thickness and the largest normal mismatch.

    Attributes
    ----------
    t_lo, t_hi : float
        Smallest and largest designed thickness, measured along the inward normal of
        either skin (equal for a constant wall).
    max_angle : float
        Largest designed angle (radians) between the outward normal of one skin and the
        reversed outward normal of the other (0 for parallel skins, the taper angle for
        a tapered wall).
    kind : str
        What made the wall (``"plate"``, ``"shell"``, ``"rib"``, ``"bend"``, ...).
    """

    t_lo: float
    t_hi: float
    max_angle: float = 0.0
    kind: str = ""

    @property
    def nominal(self) -> float:
        """Mid-range thickness (the designed thickness of a constant wall)."""
        return 0.5 * (self.t_lo + self.t_hi)

    @property
    def tapered(self) -> bool:
        """True when the wall's thickness varies by design."""
        return self.t_hi > self.t_lo * (1.0 + 1e-9) or self.max_angle > 0.0


class WallBook:
    """Registry of the walls of one part; a wall id indexes :attr:`walls`."""

    def __init__(self) -> None:
        self.walls: list[Wall] = []

    def new(self, t_lo: float, t_hi: float | None = None, max_angle: float = 0.0, kind: str = "") -> int:
        """Register a wall and return its id."""
        t_hi = t_lo if t_hi is None else t_hi
        if not (0 < t_lo <= t_hi):
            raise MidSurfError(f"wall thickness range must satisfy 0 < t_lo <= t_hi, got {t_lo}, {t_hi}")
        self.walls.append(Wall(float(t_lo), float(t_hi), float(max_angle), kind))
        return len(self.walls) - 1

    def __getitem__(self, wall_id: int) -> Wall:
        return self.walls[wall_id]

    def __len__(self) -> int:
        return len(self.walls)


def _faces(shape: TopoDS_Shape) -> list:
    m = face_map(shape)
    return [TopoDS.Face_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


@dataclass
class TaggedShape:
    """A shape and the tag set of each face, aligned with the canonical face map.

    Attributes
    ----------
    shape : TopoDS_Shape
    tags : list of frozenset
        ``tags[i]`` are the :data:`Tag` values ``(wall, side)`` of canonical face ``i``.
    """

    shape: TopoDS_Shape
    tags: list = field(default_factory=list)

    def __post_init__(self) -> None:
        self._map = face_map(self.shape)
        if len(self.tags) != self._map.Extent():
            raise MidSurfError(f"{len(self.tags)} tag sets for {self._map.Extent()} faces")

    @classmethod
    def from_rule(cls, shape: TopoDS_Shape, rule: Callable[[object], Iterable]) -> "TaggedShape":
        """Tag every face of a fresh primitive with ``rule(face) -> tags``."""
        return cls(shape, [frozenset(rule(f)) for f in _faces(shape)])

    @classmethod
    def uniform(cls, shape: TopoDS_Shape, tag=LATERAL_TAG) -> "TaggedShape":
        """Give every face the same tag (lateral by default: cutting tools, blocks)."""
        return cls.from_rule(shape, lambda f: [tag])

    @property
    def n_faces(self) -> int:
        return self._map.Extent()

    def face(self, i: int):
        """Canonical face ``i`` (the instance stored in the face map)."""
        return TopoDS.Face_s(self._map.FindKey(i + 1))

    def faces(self) -> list:
        return [self.face(i) for i in range(self.n_faces)]

    def index(self, face) -> int:
        """Canonical id of ``face`` (by ``IsSame``), ``-1`` when absent."""
        return self._map.FindIndex(face) - 1

    def retag(self, i: int, tags: Iterable) -> None:
        """Replace the tags of face ``i``."""
        self.tags[i] = frozenset(tags)


def propagate(op, inputs: Sequence[TaggedShape], result: TopoDS_Shape, new_tags: Callable | None = None) -> TaggedShape:
    """Carry tags from ``inputs`` to the faces of ``result`` through ``op``'s history.

    Parameters
    ----------
    op
        A built OCCT ``BRepBuilderAPI_MakeShape`` (``Modified``, ``Generated``,
        ``IsDeleted``).
    inputs
        The tagged operands.
    result
        ``op.Shape()`` (possibly after simplification).
    new_tags
        ``new_tags(face) -> tags`` for result faces that no input face maps to (fillet
        faces); when ``None`` such a face is an error.

    Raises
    ------
    MidSurfError
        A result face received no tag.
    """
    rmap = face_map(result)
    out: list[set] = [set() for _ in range(rmap.Extent())]
    for ts in inputs:
        for k in range(ts.n_faces):
            f = ts.face(k)
            tags = ts.tags[k]
            mod = list(op.Modified(f))
            images = mod if mod else ([] if op.IsDeleted(f) else [f])
            images += [g for g in op.Generated(f) if g.ShapeType() == TopAbs_FACE]
            for g in images:
                i = rmap.FindIndex(g)
                if i:
                    out[i - 1] |= tags
    for i, tags in enumerate(out):
        if not tags:
            if new_tags is None:
                raise MidSurfError(f"face {i} of the result carries no construction tag")
            out[i] = set(new_tags(TopoDS.Face_s(rmap.FindKey(i + 1))))
    return TaggedShape(result, [frozenset(t) for t in out])


def _one_solid(shape: TopoDS_Shape, what: str) -> TopoDS_Shape:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_SOLID, m)
    if m.Extent() != 1:
        raise MidSurfError(f"{what}: result has {m.Extent()} solids, expected 1")
    return TopoDS.Solid_s(m.FindKey(1))


def _boolean(op_cls, base: TaggedShape, tools: Sequence[TaggedShape], what: str) -> TaggedShape:
    if not tools:
        return base
    op = op_cls()
    args = TopTools_ListOfShape()
    args.Append(base.shape)
    tl = TopTools_ListOfShape()
    for t in tools:
        tl.Append(t.shape)
    op.SetArguments(args)
    op.SetTools(tl)
    op.SetRunParallel(False)
    if BOOLEAN_FUZZY:
        op.SetFuzzyValue(BOOLEAN_FUZZY)
    op.Build()
    if not op.IsDone():
        raise MidSurfError(f"{what} failed")
    op.SimplifyResult(True, True, SIMPLIFY_ANGULAR_TOL)
    result = op.Shape()
    return propagate(op, [base, *tools], result)


def fuse(base: TaggedShape, tools: Sequence[TaggedShape]) -> TaggedShape:
    """Boolean union in one call (one argument, many tools), simplified, with tags."""
    return _boolean(BRepAlgoAPI_Fuse, base, tools, "fuse")


def cut(base: TaggedShape, tools: Sequence[TaggedShape]) -> TaggedShape:
    """Boolean difference, simplified, with tags (tool faces usually lateral)."""
    return _boolean(BRepAlgoAPI_Cut, base, tools, "cut")


def shell(solid: TopoDS_Shape, open_faces: Sequence, thickness: float, book: WallBook, kind: str = "shell") -> TaggedShape:
    """Hollow a solid inwards (``MakeThickSolidByJoin``), tagging from construction.

    Each remaining outer face becomes the ``+`` skin of a new wall of ``thickness``;
    its ``Generated`` inner offset is the ``-`` skin; the open faces come back as the
    lateral rim. Faces without an offset partner (an outer fillet whose radius is
    below the thickness has a sharp inner corner) keep their ``+`` tag and stay
    unpaired.
    """
    lst = TopTools_ListOfShape()
    for f in open_faces:
        lst.Append(f)
    mk = BRepOffsetAPI_MakeThickSolid()
    mk.MakeThickSolidByJoin(solid, lst, -thickness, OFFSET_TOL, BRepOffset_Skin, True, False, GeomAbs_Arc)
    mk.Build()
    if not mk.IsDone():
        raise MidSurfError("shell (MakeThickSolidByJoin) failed")
    result = mk.Shape()
    rmap = face_map(result)
    out: list[set] = [set() for _ in range(rmap.Extent())]
    open_map = TopTools_IndexedMapOfShape()
    for f in open_faces:
        open_map.Add(f)
    for f in _faces(solid):
        is_open = open_map.Contains(f)
        if is_open:
            plus = minus = LATERAL_TAG
        else:
            w = book.new(thickness, kind=kind)
            plus, minus = (w, PLUS), (w, MINUS)
        mod = list(mk.Modified(f))
        images = mod if mod else ([] if mk.IsDeleted(f) else [f])
        for g in images:
            i = rmap.FindIndex(g)
            if i:
                out[i - 1].add(plus)
        for g in mk.Generated(f):
            if g.ShapeType() != TopAbs_FACE:
                continue
            i = rmap.FindIndex(g)
            if i:
                out[i - 1].add(minus)
    for i, tags in enumerate(out):
        if not tags:
            raise MidSurfError(f"shell: face {i} carries no construction tag")
    return TaggedShape(_one_solid(result, "shell"), [frozenset(t) for t in out])


def _edges(shape: TopoDS_Shape) -> list:
    m = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, m)
    return [TopoDS.Edge_s(m.FindKey(i)) for i in range(1, m.Extent() + 1)]


def fillet(ts: TaggedShape, radius: float, edge_filter: Callable, new_tags: Callable | None = None) -> TaggedShape:
    """Fillet the edges selected by ``edge_filter(edge) -> bool``.

    The fillet faces (``Generated(edge)``) get ``new_tags(face)`` (lateral by default);
    neighbouring faces follow ``Modified``.
    """
    mk = BRepFilletAPI_MakeFillet(ts.shape)
    n = 0
    for e in _edges(ts.shape):
        if edge_filter(e):
            mk.Add(radius, e)
            n += 1
    if n == 0:
        return ts
    mk.Build()
    if not mk.IsDone():
        raise MidSurfError("fillet failed")
    return propagate(mk, [ts], mk.Shape(), new_tags or (lambda f: [LATERAL_TAG]))


def split_faces(ts: TaggedShape, edges: Sequence) -> TaggedShape:
    """Split faces with edge tools lying on them (``BRepAlgoAPI_Splitter``), keeping tags.

    The edges must lie on the faces and overshoot their boundary; the result is still
    one solid whose split faces inherit the tags of the face they came from.
    """
    if not edges:
        return ts
    sp = BRepAlgoAPI_Splitter()
    args = TopTools_ListOfShape()
    args.Append(ts.shape)
    tools = TopTools_ListOfShape()
    for e in edges:
        tools.Append(e)
    sp.SetArguments(args)
    sp.SetTools(tools)
    sp.SetRunParallel(False)
    sp.Build()
    if not sp.IsDone():
        raise MidSurfError("split failed")
    result = _one_solid(sp.Shape(), "split")
    return propagate(sp, [ts], result)


# ---------------------------------------------------------------------------- ray test


@dataclass(frozen=True)
class RayConfig:
    """Settings of the ray test.

    Attributes
    ----------
    grid : int
        Samples per parameter direction (``grid x grid`` candidates per face, those
        inside the trimmed face are kept).
    fallback_grid : int
        Finer grid used when fewer than ``min_samples`` points fall inside a face.
    min_samples : int
        Smallest number of inside samples wanted per face.
    rel_tol : float
        Relative tolerance on the designed thickness range.
    abs_tol : float
        Absolute tolerance on the distance (mm).
    angle_tol_deg : float
        Extra angle (degrees) allowed beyond the wall's designed ``max_angle``.
    min_score : float
        Keep a candidate when ``max(s_ij, s_ji)`` reaches this.
    start : float
        Rays start this far along the ray, to skip the emitting face (mm).
    """

    grid: int = 5
    fallback_grid: int = 11
    min_samples: int = 3
    rel_tol: float = 0.02
    abs_tol: float = 1e-3
    angle_tol_deg: float = 2.0
    min_score: float = 0.2
    start: float = 1e-4


@dataclass(frozen=True)
class FaceRays:
    """The first hits of the inward rays of one face.

    ``hit_face[k] = -1`` when ray ``k`` hit nothing; ``cos[k]`` is the dot product of
    the emitting outward normal and the outward normal of the hit face at the hit.
    """

    hit_face: np.ndarray
    dist: np.ndarray
    cos: np.ndarray

    @property
    def n(self) -> int:
        return int(len(self.hit_face))


def _unit_normal(surf: BRepAdaptor_Surface, u: float, v: float, reversed_: bool):
    p = gp_Pnt()
    du, dv = gp_Vec(), gp_Vec()
    surf.D1(u, v, p, du, dv)
    n = du.Crossed(dv)
    mag = n.Magnitude()
    if mag < 1e-12:
        return p, None
    n.Divide(mag)
    if reversed_:
        n.Reverse()
    return p, n


def _face_samples(face, grid: int):
    umin, umax, vmin, vmax = BRepTools.UVBounds_s(face)
    cls = BRepTopAdaptor_FClass2d(face, 1e-7)
    out = []
    for a in range(grid):
        u = umin + (a + 0.5) / grid * (umax - umin)
        for b in range(grid):
            v = vmin + (b + 0.5) / grid * (vmax - vmin)
            if cls.Perform(gp_Pnt2d(u, v)) == TopAbs_IN:
                out.append((u, v))
    return out


class _Caster:
    """Shared intersector and per-face surface adaptors of one shape."""

    def __init__(self, shape: TopoDS_Shape, fmap: TopTools_IndexedMapOfShape):
        self.fmap = fmap
        self.si = IntCurvesFace_ShapeIntersector()
        self.si.Load(shape, 1e-6)
        self._surf: dict[int, tuple] = {}

    def surf(self, i: int):
        s = self._surf.get(i)
        if s is None:
            face = TopoDS.Face_s(self.fmap.FindKey(i + 1))
            s = (face, BRepAdaptor_Surface(face), face.Orientation() == TopAbs_REVERSED)
            self._surf[i] = s
        return s


def cast_face_rays(caster: _Caster, i: int, cfg: RayConfig) -> FaceRays:
    """Cast the inward rays of face ``i`` (see :class:`RayConfig`)."""
    face, surf, rev = caster.surf(i)
    uv = _face_samples(face, cfg.grid)
    if len(uv) < cfg.min_samples:
        uv = _face_samples(face, cfg.fallback_grid)
    hit = np.full(len(uv), -1, dtype=np.int64)
    dist = np.full(len(uv), np.inf)
    cos = np.zeros(len(uv))
    si = caster.si
    for k, (u, v) in enumerate(uv):
        p, n = _unit_normal(surf, u, v, rev)
        if n is None:
            continue
        si.PerformNearest(gp_Lin(p, gp_Dir(-n.X(), -n.Y(), -n.Z())), cfg.start, 1e9)
        if not si.IsDone() or si.NbPnt() < 1:
            continue
        j = caster.fmap.FindIndex(si.Face(1)) - 1
        if j < 0:
            continue
        _, surf_j, rev_j = caster.surf(j)
        _, nj = _unit_normal(surf_j, si.UParameter(1), si.VParameter(1), rev_j)
        hit[k] = j
        dist[k] = si.WParameter(1)
        cos[k] = n.Dot(nj) if nj is not None else 0.0
    return FaceRays(hit, dist, cos)


def pair_score(rays: FaceRays, j: int, wall: Wall, cfg: RayConfig) -> float:
    """Fraction of the samples of a face whose first hit supports face ``j`` across ``wall``."""
    if rays.n == 0:
        return 0.0
    angle = wall.max_angle + math.radians(cfg.angle_tol_deg)
    lo = wall.t_lo * math.cos(wall.max_angle) * (1.0 - cfg.rel_tol) - cfg.abs_tol
    hi = wall.t_hi / max(math.cos(wall.max_angle), 1e-6) * (1.0 + cfg.rel_tol) + cfg.abs_tol
    ok = (rays.hit_face == j) & (rays.dist >= lo) & (rays.dist <= hi) & (rays.cos <= -math.cos(angle))
    return float(ok.sum()) / rays.n


@dataclass(frozen=True)
class LabelResult:
    """Construction labels of a final shape.

    Attributes
    ----------
    relations : int array [R, 2]
        Support relations ``(i, j)``, ``i < j``, sorted.
    walls : int array [R]
        Wall id of each relation (the smallest shared wall when several).
    thickness : float array [R, 2]
        Designed thickness range ``(t_lo, t_hi)`` of each relation's wall.
    max_angle : float array [R]
        Designed normal mismatch (radians) of each relation's wall.
    scores : float array [R, 2]
        ``(s_ij, s_ji)`` of the ray test.
    n_candidates : int
        Same-wall opposite-side candidates before the ray test.
    lateral : tuple of int
        Faces tagged lateral (only ``side == 0`` tags).
    face_tags : list of list
        The final tags of every face, ``[[wall, side], ...]``.
    """

    relations: np.ndarray
    walls: np.ndarray
    thickness: np.ndarray
    max_angle: np.ndarray
    scores: np.ndarray
    n_candidates: int
    lateral: tuple
    face_tags: list


def label_part(ts: TaggedShape, book: WallBook, cfg: RayConfig = RayConfig(), cast: Callable | None = None) -> LabelResult:
    """Support relations of a tagged final shape (see the module docstring); ``cast(i) -> FaceRays``
    replaces :func:`cast_face_rays` (``synth-4``: :class:`~midsurf_lib.synth.meshrays.MeshRays`)."""
    plus: dict[int, list[int]] = {}
    minus: dict[int, list[int]] = {}
    lateral = []
    for i, tags in enumerate(ts.tags):
        sided = [(w, s) for w, s in tags if s != LATERAL]
        if not sided:
            lateral.append(i)
        for w, s in sided:
            (plus if s == PLUS else minus).setdefault(w, []).append(i)
    cand: dict[tuple[int, int], list[int]] = {}
    for w in sorted(plus):
        for a in plus[w]:
            for b in minus.get(w, ()):
                if a == b:
                    continue
                cand.setdefault((min(a, b), max(a, b)), []).append(w)
    if cast is None:
        caster = _Caster(ts.shape, ts._map)
        cast = lambda i: cast_face_rays(caster, i, cfg)  # noqa: E731

    rays: dict[int, FaceRays] = {}

    def get(i):
        r = rays.get(i)
        if r is None:
            r = rays[i] = cast(i)
        return r

    rel, walls, scores = [], [], []
    for (a, b), shared in sorted(cand.items()):
        for w in shared:  # a pair on several shared walls is kept by the first that passes
            wall = book[w]
            s_ab = pair_score(get(a), b, wall, cfg)
            s_ba = pair_score(get(b), a, wall, cfg)
            if max(s_ab, s_ba) >= cfg.min_score:
                rel.append((a, b))
                walls.append(w)
                scores.append((s_ab, s_ba))
                break
    walls_a = np.array(walls, dtype=np.int64)
    return LabelResult(
        relations=np.array(rel, dtype=np.int64).reshape(-1, 2),
        walls=walls_a,
        thickness=np.array([[book[w].t_lo, book[w].t_hi] for w in walls], dtype=float).reshape(-1, 2),
        max_angle=np.array([book[w].max_angle for w in walls], dtype=float),
        scores=np.array(scores, dtype=float).reshape(-1, 2),
        n_candidates=len(cand),
        lateral=tuple(lateral),
        face_tags=[sorted([int(w), int(s)] for w, s in tags) for tags in ts.tags],
    )
