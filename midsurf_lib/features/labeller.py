"""A gauge-aware geometric labeller that proposes support relations on real parts.

Real parts come without construction history, so their labels cannot be read off a
generator (``midsurf_lib.synth.labels`` does that for synthetic parts). This module
proposes them from the geometry alone; a per-model audit (render + corrections, see
``docs/real_benchmark.md``) then accepts or fixes the proposal.

Procedure (``propose_relations``)
    1. *Through-rays.* Every face gets about ``rays_per_face`` area-stratified points on
       its triangles (:func:`~midsurf_lib.features.raycast.stratified_ray_origins`).
       From each point a ray goes *into* the material (against the outward normal). Its
       first hit is the face the material exits through, at distance ``d`` (the local
       wall thickness along the normal).
    2. *Opposition.* A hit counts for the ordered pair ``(i, j)`` when the exit
       triangle's outward normal is within ``max_angle_deg`` of the ray direction (the two
       faces look away from each other across the material) and ``j != i``.
    3. *Coverage.* ``f_ij`` = area fraction of face ``i`` whose rays exit through ``j``
       by an opposing hit. A candidate needs ``max(f_ij, f_ji) >= min_coverage`` (the
       max, not the min: a small face against a big one covers itself fully, the big one
       hardly at all).
    4. *Thinness.* The pair's thickness ``d_ij`` is the area-weighted median of its
       opposing-hit distances (both directions). The wall must be thin compared with the
       extent of the faces that bound it: ``d_ij <= max_aspect * w_ij``, where the width
       of a face is ``w = 2 A / P`` (area over half the boundary length; a strip's width,
       half a square's side) and ``w_ij`` is the width of the face that covers itself by
       at least ``min_coverage`` (the smaller one when both do), or the wider of the two
       when each covers at least ``mutual_coverage`` of the other (two faces that face
       each other all over, like the inner and outer cylinder of a tight bend, whose
       inner face is narrow). This rejects the long axis of a rib (rib top against the
       plate below) and the web between two holes.
       *Union coverage* (since ``ray-gauge-3``, ``union_coverage``): for the mutual test a
       face's coverage is summed over all its partners of the pair's thickness (within
       ``gauge_tol``). A skin split into several faces (a ring's outer wall cut in two, the
       floor strips between a heatsink's fins, small faces split off a case's skin) then
       covers the face opposite as one face would; before, each piece covered too
       little, the narrow width decided, and the wall stayed lateral.
       *Patches* (since ``ray-gauge-2``): a wall skin is often split into narrow faces
       (the rounded side wall of a moulded shell, modelled as a row of B-spline strips).
       Each strip alone is narrower than the wall is thick, yet together they are one
       wide skin. So the width of a face is that of its *patch*: the faces joined to it
       by smooth (tangent) edges that have a candidate pair of the same thickness
       (within ``gauge_tol``), with ``w = 2 A / P`` over the union (shared edges do not
       count in ``P``). A pair passes on its faces' widths (``d <= max_aspect * w``) or on
       its patches' widths with a stricter bound (``d <= patch_aspect * w_patch``: a wall
       pieced together from strips must be clearly thin, so chunky blocks whose smooth
       faces add up to a wide patch stay rejected). Sharp edges never
       join faces, so the strips of a ledge around a rectangular cut-out, or a rib top
       between its two sides, stay narrow and are still rejected.
    5. *Gauges.* The area-weighted histogram of the accepted distances gives the part's
       thickness classes (``gauges``, the modes within ``gauge_tol``). Pairs whose
       thickness is far from every class are flagged for the audit, not removed.
    6. *Composition.* The accepted relations are composed (Algorithm 1). Edges that close
       an odd cycle cannot be real support relations of one wall: the weakest edge of a
       non-bipartite component (lowest coverage) is dropped until the component is
       bipartite; every drop is recorded for the audit.

Limits (also in the docs): thick regions that are about as thick as they are wide
(bosses, pads, blocks) fall on either side of the thinness test; walls whose two sides
are split into many small faces pair only where the rays land; tangent-continuous fillets
and bends pair when their curvature centres coincide within the ray tolerance, else
they stay lateral.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from midsurf_lib.compose import compose
from midsurf_lib.features.raycast import first_hits, stratified_ray_origins, triangle_normals
from midsurf_lib.features.shape import face_widths, patch_widths

__all__ = ["LABELLER_VERSION", "LabellerConfig", "Proposal", "candidate_pairs", "closing_faces", "face_widths", "opposing_hits",
           "pair_measurements", "propose_relations"]

#: Bump when the procedure changes; label files record it.
LABELLER_VERSION = "ray-gauge-4"


@dataclass(frozen=True)
class LabellerConfig:
    """Settings of :func:`propose_relations` (module docstring, steps 1-6)."""

    rays_per_face: int = 64
    max_angle_deg: float = 30.0
    min_coverage: float = 0.2
    max_aspect: float = 1.0
    patch_aspect: float = 0.5
    mutual_coverage: float = 0.5
    gauge_tol: float = 0.1
    offset: float = 1e-6
    #: Since ``ray-gauge-3`` (off reproduces ``ray-gauge-2``): the mutual test of step 4
    #: sums a face's coverage over all its partners of the same thickness (within
    #: ``gauge_tol``), so a skin split into several faces opposite one face counts as one
    #: (``benchmarks/labeller_union_probe.py``).
    union_coverage: bool = True
    #: Since ``ray-gauge-4`` (``docs/convention.md``; all three off reproduce ``ray-gauge-3``):
    #: a *fringe* face (narrower than ``backing_width`` thicknesses and joined by a smooth
    #: edge to a face that is backed at the pair's thickness over ``full_coverage`` of its
    #: area) pairs only where it is itself backed that well (its coverage summed over its
    #: partners of that thickness). An edge round, a third of whose rays reach the skin
    #: opposite, is the fringe of the skin it rounds off and no longer pairs (rule R5); a
    #: strip of a curved wall is backed all over and still does, and so does a narrow face
    #: that lies over regions of several thicknesses without rounding off a skin. 0 turns
    #: the test off.
    full_coverage: float = 0.5
    backing_width: float = 2.0
    #: The thinness test also accepts a pair that is thin against its *wall's* extent: the
    #: faces on each side that are joined to it by an edge and face the other side at the
    #: same thickness, grown until no face is added; ``w = 2 A / P`` of each side's union,
    #: the smaller of the two (rule R1: a small face of a skin is as thin as its skin).
    wall_extent: bool = True
    #: With mutual coverage the wider face's width decides only while ``d`` is at most this
    #: many times the covering faces' width (``ray-gauge-4``; 0 turns the cap off).
    mutual_narrow: float = 1.5
    #: Of two accepted walls that close each other's edges (each face of each meets both
    #: skins of the other: the sides of a slat between two slots against the plate's
    #: skins), the one of smaller area is dropped: its faces are lateral (rules R5, R6).
    closing_faces: bool = True

    def to_json(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Proposal:
    """What the labeller proposes for one model.

    Attributes
    ----------
    relations : int array [R, 2]
        Proposed support relations, ``i < j``, sorted.
    thickness : float array [R]
        Median opposing-ray distance of each relation.
    coverage : float array [R, 2]
        ``(f_ij, f_ji)`` of each relation.
    gauges : tuple of float
        Thickness classes of the part (area-weighted modes of the relation distances).
    off_gauge : tuple of (int, int)
        Relations whose thickness is outside every class (audit hints).
    dropped : tuple of (int, int)
        Edges removed to make the composition bipartite (audit hints).
    rejected_thick : int
        Candidate pairs rejected by the thinness test.
    rejected_partial : int
        Candidate pairs rejected because no covering face is backed at the pair's
        thickness over ``full_coverage`` of its area (edge rounds against a skin).
    closing : tuple of int
        Faces of walls dropped because they close a larger wall's edges (rules R5, R6).
    """

    relations: np.ndarray
    thickness: np.ndarray
    coverage: np.ndarray
    gauges: tuple
    off_gauge: tuple
    dropped: tuple
    rejected_thick: int
    config: LabellerConfig = field(default_factory=LabellerConfig)
    rejected_partial: int = 0
    closing: tuple = ()

    def category(self, rel_tol: float = 0.05) -> tuple[str, bool]:
        """``(category, multi_wall)`` in the MidSurf-format sense.

        Constant when every relation's thickness is within ``rel_tol`` of the median;
        multi-wall when the part has more than one thickness class.
        """
        if len(self.thickness) == 0:
            return "constant", False
        med = float(np.median(self.thickness))
        if np.all(np.abs(self.thickness - med) <= rel_tol * med):
            return "constant", False
        return "variable", len(self.gauges) > 1


def _patch_widths(model, cand_thick: dict, tol: float) -> np.ndarray:
    """Width ``2 A / P`` of each face's smooth patch of equal-thickness candidates (step 4)."""
    from midsurf_lib.brep import CONVEXITY

    def joins(i, j, conv):
        ti, tj = cand_thick.get(int(i)), cand_thick.get(int(j))
        if conv != CONVEXITY["smooth"] or not ti or not tj:
            return False
        return any(abs(a - b) <= tol * max(a, b) for a in ti for b in tj)

    edges = np.asarray(model.adj_edges, np.int64).reshape(-1, 2)
    keep = np.array([joins(i, j, c) for (i, j), c in zip(edges, model.adj_convexity)], bool).reshape(-1)
    return patch_widths(model, keep)


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cw = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cw, 0.5 * cw[-1])])


def _gauges(thickness: np.ndarray, weight: np.ndarray, tol: float) -> tuple:
    """Greedy area-weighted modes: heaviest thickness first, absorb within ``tol``."""
    left = np.ones(len(thickness), bool)
    out = []
    while left.any():
        idx = np.flatnonzero(left)
        k = idx[np.argmax(weight[idx])]
        near = left & (np.abs(thickness - thickness[k]) <= tol * thickness[k])
        out.append(float(np.average(thickness[near], weights=weight[near])))
        left &= ~near
    return tuple(sorted(out))


def _make_bipartite(rel: list, cov: dict) -> tuple[list, list]:
    """Drop the lowest-coverage edge of each non-bipartite component until none is left."""
    dropped = []
    rel = list(rel)
    while True:
        comp = compose(rel)
        if comp.is_valid:
            return rel, dropped
        bad = set(comp.non_bipartite[0])
        inside = [e for e in rel if e[0] in bad and e[1] in bad]
        worst = min(inside, key=lambda e: (max(cov[e]), e))
        rel.remove(worst)
        dropped.append(worst)


def _union_coverage(cand: list, tol: float) -> dict:
    """``{(a, b): (U_a, U_b)}``: each face's coverage summed over its same-thickness partners.

    ``U_a`` adds ``f_ab'`` over every candidate ``(a, b')`` whose thickness is within
    ``tol`` of the pair's (``b`` itself included), so a skin split into faces opposite one
    face covers it as one face would.
    """
    by_face: dict = {}
    for a, b, fab, fba, d in cand:
        by_face.setdefault(a, []).append((fab, d))
        by_face.setdefault(b, []).append((fba, d))

    def total(f, d):
        return sum(c for c, d2 in by_face[f] if abs(d2 - d) <= tol * d)

    return {(a, b): (total(a, d), total(b, d)) for a, b, fab, fba, d in cand}



def _set_width(model, faces: set, perim: np.ndarray, edge_len: dict) -> float:
    """``2 A / P`` of a set of faces (edges shared inside the set leave ``P``)."""
    fs = sorted(faces)
    area = float(np.sum(np.asarray(model.area, float)[fs]))
    inner = sum(edge_len.get((a, b), 0.0) for k, a in enumerate(fs) for b in fs[k + 1 :])
    return 2.0 * area / max(float(np.sum(perim[fs])) - 2.0 * inner, 1e-12)


def _smooth_neighbours(model) -> dict:
    """``{face: set}`` of the faces joined to each face by a smooth (tangent) edge."""
    from midsurf_lib.brep import CONVEXITY

    out: dict = {}
    edges = np.asarray(model.adj_edges, np.int64).reshape(-1, 2)
    for (a, b), c in zip(edges.tolist(), np.asarray(model.adj_convexity).reshape(-1).tolist()):
        if a != b and c == CONVEXITY["smooth"]:
            out.setdefault(a, set()).add(b)
            out.setdefault(b, set()).add(a)
    return out


def _fringe_backing(model, pairs: list, union: dict, face_w: np.ndarray, config):
    """``backing(f, d)``: face ``f``'s backing at thickness ``d`` over ``full_coverage``,
    or 1 when ``f`` is no fringe (step 4b, rule R5).

    A fringe is narrower than ``backing_width * d`` and joined by a smooth edge to a face
    backed at ``d`` over ``full_coverage`` of its area: the round at a skin's edge. A face's
    backing at ``d`` is its coverage summed over its partners of that thickness.
    """
    smooth = _smooth_neighbours(model)
    tol, full = config.gauge_tol, config.full_coverage
    backed: dict = {}
    for a, b, _, _, d in pairs:
        ua, ub = union[(a, b)]
        backed.setdefault(a, []).append((d, ua))
        backed.setdefault(b, []).append((d, ub))

    def at(f, d):
        return max((u for d2, u in backed.get(f, ()) if abs(d2 - d) <= tol * d), default=0.0)

    def backing(f, d):
        own = at(f, d)
        if own >= full or face_w[f] >= config.backing_width * d:
            return 1.0
        return own / full if any(at(g, d) >= full for g in smooth.get(f, ())) else 1.0

    return backing


def _neighbours(model) -> tuple[dict, dict]:
    """Face adjacency as ``{face: set}`` and the shared edge length of each pair ``(i < j)``."""
    nb: dict = {}
    length: dict = {}
    edges = np.asarray(model.adj_edges, np.int64).reshape(-1, 2)
    for (a, b), w in zip(edges.tolist(), np.asarray(model.adj_length, float).reshape(-1).tolist()):
        if a == b:
            continue
        nb.setdefault(a, set()).add(b)
        nb.setdefault(b, set()).add(a)
        key = (min(a, b), max(a, b))
        length[key] = length.get(key, 0.0) + w
    return nb, length


def _wall_widths(model, pairs: list, tol: float) -> dict:
    """``{(a, b): w}``: the width of the wall each candidate pair bounds (rule R1).

    Each side starts as the pair's face. A face ``f`` with a candidate ``(f, g)`` of the
    pair's thickness (within ``tol``) joins a side when ``g`` is on the other side (two
    pieces of one skin facing the same face, even where ribs standing on the skin keep
    them apart), or when ``f`` shares a smooth edge with the side and ``g`` one with the
    other side (then ``g`` joins the other side: a bend joins its legs; the sides of a
    block, meeting at sharp corners, do not join). Grown until nothing joins;
    ``w`` is the smaller ``2 A / P`` of the two sides' unions (``P`` leaves out the edges
    shared inside a side). A rib never joins the plate it stands on: its sides are of
    another thickness.
    """
    from midsurf_lib.features.shape import face_perimeters

    nb, edge_len = _neighbours(model)
    smooth = _smooth_neighbours(model)
    perim = face_perimeters(model)
    partners: dict = {}
    for a, b, _, _, d in pairs:
        partners.setdefault(a, []).append((b, d))
        partners.setdefault(b, []).append((a, d))
    out = {}
    for a, b, _, _, d in pairs:
        same = {f: [g for g, d2 in partners[f] if abs(d2 - d) <= tol * d] for f in partners}
        side_a, side_b = {a}, {b}
        grown = True
        while grown:
            grown = False
            for mine, other in ((side_a, side_b), (side_b, side_a)):
                near_mine = set().union(*(smooth.get(f, ()) for f in mine))
                near_other = set().union(*(smooth.get(f, ()) for f in other))
                for f in sorted(set(same) - side_a - side_b):
                    for g in same[f]:
                        if g in other or (f in near_mine and g in near_other and g not in mine):
                            mine.add(f)
                            other.add(g)
                            grown = True
                            break
        out[(a, b)] = min(_set_width(model, side, perim, edge_len) for side in (side_a, side_b))
    return out


def closing_faces(model, relations) -> dict:
    """``{face: relations}``: faces that share an edge with both skins of a relation.

    Such a face closes a wall's edge: a side face, a bore or a slot side through the wall,
    the side of a slat between two cut-outs, and also the skin a rib stands on (it meets
    both of the rib's sides along the rib's root).
    """
    nb, _ = _neighbours(model)
    out: dict = {}
    for a, b in relations:
        for f in nb.get(int(a), set()) & nb.get(int(b), set()):
            out.setdefault(f, []).append((int(a), int(b)))
    return out


def _drop_closing(model, rel: list) -> tuple[list, set]:
    """Step 4c: of two walls that close each other's edges, drop the smaller (rules R5, R6).

    Walls ``(f, g)`` and ``(a, b)`` close each other when each of ``f`` and ``g`` meets both
    ``a`` and ``b`` and each of ``a`` and ``b`` meets both ``f`` and ``g``: the two sides of a
    slat between two slots against the plate's two skins, or two bores with a ligament
    between them. A rib on a plate is no such case (the plate's top meets both of the
    rib's sides, its bottom neither), nor is a flange at a wall's end (the wall's outer
    skin meets both of the flange's skins, its inner skin neither). Of a mutual pair the
    one of smaller face area is a pair of lateral faces and is dropped. Returns the
    relations kept and the faces of the dropped ones.
    """
    area = np.asarray(model.area, float)
    closes = closing_faces(model, rel)
    drop = set()
    for e in rel:
        for w in set(closes.get(e[0], ())) & set(closes.get(e[1], ())):
            if w != e and all(e in closes.get(x, ()) for x in w):
                drop.add(min((e, w), key=lambda p: (area[list(p)].sum(), p)))
    kept = [e for e in rel if e not in drop]
    return kept, {f for e in drop for f in e}


def opposing_hits(model, config: LabellerConfig = LabellerConfig()) -> tuple:
    """Steps 1-3: the opposing through-ray hits of a model and the coverage they give.

    Returns ``(i, j, w, d, frac)``: per opposing hit the ray's face ``i``, the exit face
    ``j``, the ray's area weight ``w`` and the exit distance ``d``; and ``frac``, a dict
    ``{(i, j): f_ij}`` of the area fraction of face ``i`` whose rays exit through ``j``.
    """
    n = model.n_faces
    verts, tris, owner_t = model.tri_vertices, model.tri_faces, model.tri_face_id
    pts, nrm, w, owner = stratified_ray_origins(verts, tris, owner_t, n, config.rays_per_face)
    eps = config.offset * float(model.diag)
    prim, dist = first_hits(verts, tris, pts - eps * nrm, -nrm)
    hit = prim >= 0
    tri_n, _ = triangle_normals(verts, tris)
    face_area = np.bincount(owner, weights=w, minlength=n)
    cos_min = np.cos(np.radians(config.max_angle_deg))
    j = np.where(hit, owner_t[np.where(hit, prim, 0)], -1)
    opposing = hit & (j != owner) & (np.einsum("ij,ij->i", tri_n[np.where(hit, prim, 0)], -nrm) >= cos_min)
    i_o, j_o, w_o, d_o = owner[opposing], j[opposing], w[opposing], dist[opposing] + eps

    key = i_o.astype(np.int64) * n + j_o
    uniq, inv = np.unique(key, return_inverse=True)
    wsum = np.bincount(inv, weights=w_o)
    frac = {}
    for k, s in zip(uniq, wsum):
        frac[(int(k // n), int(k % n))] = s / max(face_area[int(k // n)], 1e-300)
    return i_o, j_o, w_o, d_o, frac


def candidate_pairs(model, config: LabellerConfig = LabellerConfig(), hits: tuple | None = None) -> tuple[dict, dict]:
    """Steps 3-4 for every face pair with an opposing hit, as ratios to the limits.

    Returns ``(short, cand)``. ``short`` maps the pairs that fail the coverage test to
    ``max(f_ab, f_ba) / min_coverage`` (below 1). ``cand`` maps the others, in sorted
    order, to ``(f_ab, f_ba, d, ratio, backing)``: ``d`` the pair's thickness, ``ratio``
    the thinness test as ``min(d / (max_aspect * w), d / (patch_aspect * w_patch),
    d / (max_aspect * w_wall))`` over the widths step 4 picks (the wall's width only with
    ``wall_extent``), and ``backing`` the best covering face's backing at the pair's
    thickness over ``full_coverage``, 1 for a face that is no fringe or when the test is
    off (step 4b). The pair
    passes when ``ratio <= 1`` and ``backing >= 1``.
    """
    i_o, j_o, w_o, d_o, frac = hits if hits is not None else opposing_hits(model, config)
    short, pairs, cand_thick = {}, [], {}
    for a, b in sorted({(min(a, b), max(a, b)) for a, b in frac}):
        fab, fba = frac.get((a, b), 0.0), frac.get((b, a), 0.0)
        if max(fab, fba) < config.min_coverage:
            short[(a, b)] = max(fab, fba) / config.min_coverage
            continue
        sel = ((i_o == a) & (j_o == b)) | ((i_o == b) & (j_o == a))
        d = _weighted_median(d_o[sel], w_o[sel])
        pairs.append((a, b, fab, fba, d))
        for f in (a, b):
            cand_thick.setdefault(f, []).append(d)
    face_w, patch_w = face_widths(model), _patch_widths(model, cand_thick, config.gauge_tol)
    need_union = config.union_coverage or config.full_coverage > 0
    union = _union_coverage(pairs, config.gauge_tol) if need_union else None
    wall_w = _wall_widths(model, pairs, config.gauge_tol) if config.wall_extent else None
    backing_of = _fringe_backing(model, pairs, union, face_w, config) if config.full_coverage > 0 else None
    cand = {}
    for a, b, fab, fba, d in pairs:
        covering = [f for f, c in ((a, fab), (b, fba)) if c >= config.min_coverage]
        # the union sums include the pair's own coverages, so they are never smaller.
        mutual = min(union[(a, b)] if config.union_coverage else (fab, fba)) >= config.mutual_coverage
        if mutual and config.mutual_narrow > 0:
            # ray-gauge-4: the wider face stands for the wall only while the covering faces
            # are not much narrower than the wall is thick: a grid of rib tops that faces the
            # plate's bottom all over is no wall (rule R5), the strips of a base between
            # fins or the inner face of a tight bend still are
            mutual = d <= config.mutual_narrow * min(face_w[f] for f in covering)

        def width(w):
            return max(w[a], w[b]) if mutual else min(w[f] for f in covering)

        ratio = min(d / max(config.max_aspect * width(face_w), 1e-300), d / max(config.patch_aspect * width(patch_w), 1e-300))
        if wall_w is not None:
            ratio = min(ratio, d / max(config.max_aspect * wall_w[(a, b)], 1e-300))
        backing = 1.0 if backing_of is None else max(backing_of(f, d) for f in covering)
        cand[(a, b)] = (fab, fba, d, ratio, backing)
    return short, cand


def propose_relations(model, config: LabellerConfig = LabellerConfig(), hits: tuple | None = None, cand: dict | None = None) -> Proposal:
    """Propose support relations for a loaded :class:`~midsurf_lib.brep.Model`.

    ``hits`` takes the result of :func:`opposing_hits` for this model and config when the
    caller already cast the rays, ``cand`` the second result of :func:`candidate_pairs`.
    """
    if cand is None:
        _, cand = candidate_pairs(model, config, hits)
    rel, thick, cov, rejected, partial = [], [], {}, 0, 0
    for (a, b), (fab, fba, d, ratio, backing) in cand.items():
        if ratio > 1.0:
            rejected += 1
            continue
        if backing < 1.0:
            partial += 1
            continue
        rel.append((a, b))
        thick.append(d)
        cov[(a, b)] = (fab, fba)
    tmap = dict(zip(rel, thick))
    closing: set = set()
    if config.closing_faces:
        rel, closing = _drop_closing(model, rel)
    rel, dropped = _make_bipartite(rel, cov)
    thickness = np.array([tmap[e] for e in rel], float)
    weight = np.array([max(cov[e][0] * model.area[e[0]], cov[e][1] * model.area[e[1]]) for e in rel], float)
    gauges = _gauges(thickness, weight, config.gauge_tol) if len(rel) else ()
    # A class that holds under 2 % of the paired area is not a gauge of the part.
    if gauges:
        share = []
        for g in gauges:
            near = np.abs(thickness - g) <= config.gauge_tol * g
            share.append(weight[near].sum() / weight.sum())
        gauges = tuple(g for g, s in zip(gauges, share) if s >= 0.02)
    off = tuple(
        e for e, t in zip(rel, thickness) if not any(abs(t - g) <= 2 * config.gauge_tol * g for g in gauges)
    )
    return Proposal(
        relations=np.array(rel, dtype=np.int64).reshape(-1, 2),
        thickness=thickness,
        coverage=np.array([cov[e] for e in rel], float).reshape(-1, 2),
        gauges=gauges,
        off_gauge=off,
        dropped=tuple(dropped),
        rejected_thick=rejected,
        config=config,
        rejected_partial=partial,
        closing=tuple(sorted(closing)),
    )


def pair_measurements(model, config: LabellerConfig = LabellerConfig()) -> np.ndarray:
    """The labeller's reading of every face pair, ``[P, 8]`` in pair-index order.

    Columns (``midsurf_lib.features.bundle.LABELLER_NAMES``): ``proposed`` (1 when
    :func:`propose_relations` keeps the pair), ``candidate`` (1 when its coverage passes
    step 3), ``f_min`` / ``f_max`` (the two coverages), ``thin`` and ``backing`` (the
    step-4 ratios ``r`` of :func:`candidate_pairs` as ``r / (1 + r)``, 0.5 at the limit;
    0 for non-candidates), ``t_over_L`` (the pair's thickness over the part's diagonal)
    and ``closing`` (1 when a face of the pair closes a larger wall's edges, step 4c).
    A scorer reading these learns where the rule is right and where it is not.
    """
    from midsurf_lib.features.bundle import LABELLER_NAMES, pair_position

    n = model.n_faces
    out = np.zeros((n * (n - 1) // 2, len(LABELLER_NAMES)), np.float64)
    if n < 2:
        return out
    hits = opposing_hits(model, config)
    frac = hits[4]
    short, cand = candidate_pairs(model, config, hits)
    prop = propose_relations(model, config, hits, cand)
    for (a, b) in {(min(a, b), max(a, b)) for a, b in frac}:
        k = pair_position(a, b, n)
        fab, fba = frac.get((a, b), 0.0), frac.get((b, a), 0.0)
        out[k, 2:4] = min(fab, fba), max(fab, fba)
    for (a, b), (_, _, d, ratio, backing) in cand.items():
        k = pair_position(a, b, n)
        out[k, 1] = 1.0
        out[k, 4] = ratio / (1.0 + ratio)
        out[k, 5] = backing / (1.0 + backing)
        out[k, 6] = d / max(float(model.diag), 1e-12)
    for a, b in prop.relations:
        out[pair_position(int(a), int(b), n), 0] = 1.0
    closing = set(prop.closing)
    for (a, b) in cand:
        if a in closing or b in closing:
            out[pair_position(a, b, n), 7] = 1.0
    return out

