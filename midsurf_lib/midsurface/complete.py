"""Group completion: lateral faces that continue one side of a wall at another thickness.

A pairing source (a rule pipeline tuned to one thickness, or a scorer that missed a
pair) can leave out a face that belongs to a wall it did group: a recess or a pad on
one side, where the wall goes on with a second gauge against the same opposite face.
The shell then has a hole exactly there, usually at a junction, where it hurts the
stiffness most (``framework_expansion_card_shell``: a 1.2 mm recess along the foot of
its 1.5 mm back wall, 18 mm of the 30 mm junction with the floor left open), or a
flange of another gauge that shares a face with the wall (the 5 mm base flange of
``openamr_camera_upper_body`` under its 3 mm floor's bottom face).

Rule (geometric, no labels): a lateral face ``f`` next to a group (sharing an edge
with one of its faces, or with a lateral face that does: the floor of a pocket sits
behind the pocket's walls, a flange's top behind its rim) joins side ``S`` of it when the inward rays from its area samples *see* the other side
(first hit on a face of the other side with an opposing normal, the same test as the
side choice of :func:`~midsurf_lib.midsurface.build_midsurface`) over at least
``min_coverage`` of its area, at a median distance between ``min_ratio`` and
``max_ratio`` times the group's own median thickness, spread little (a face parallel
to the other side), over an area at least ``min_slenderness`` thicknesses across. Partial coverage is enough: the builder trims the patch to where
the sides oppose anyway. Faces seen by two groups go to
the group whose thickness is closest; passes repeat until nothing changes (a stepped
recess of several faces joins face by face). A hole rim or a rib flank fails the ray
test (its rays run along the wall), a boss top the thickness and slenderness bounds.
"""

from __future__ import annotations

import math

import numpy as np

from midsurf_lib.midsurface.patch import _Rays, _see

__all__ = ["complete_groups"]


def complete_groups(model, groups, *, min_coverage: float = 0.3, min_ratio: float = 0.3, max_ratio: float = 1.25,
                    max_normal_angle_deg: float = 20.0, max_spread: float = 0.25, min_slenderness: float = 2.0,
                    max_passes: int = 4):  # fmt: skip
    """Add to each group the lateral faces that continue one of its sides.

    Parameters
    ----------
    model : midsurf_lib.brep.Model
    groups : Composition or sequence of (A, B)
    min_coverage : float
        Area fraction of the face whose inward rays must see the group's other side.
    min_ratio, max_ratio : float
        Bounds of the face's median ray distance over the group's median thickness.
    max_normal_angle_deg : float
        Largest angle between a ray and the outward normal of the face it hits (tighter
        than the builder's, so an oblique face, whose ray distance overstates the
        thickness, is not taken).
    min_slenderness : float
        Smallest ``sqrt(opposed area) / thickness`` of the face (a boss top or a short
        stub is no stretch of wall).
    max_spread : float
        Largest 10-90 % spread of the face's ray distances over their median (the face
        runs parallel to the other side, as a recess or a pad does).
    max_passes : int
        Passes over the lateral faces (each adds faces next to the last pass's).

    Returns
    -------
    (groups, added)
        The completed groups (a :class:`~midsurf_lib.compose.Composition` when one was
        given, non-bipartite components kept) and a list of ``(face, group, side,
        thickness_mm, coverage)`` for every face added, in order.
    """
    from midsurf_lib.compose import Composition

    comp_in = groups if hasattr(groups, "groups") and hasattr(groups, "non_bipartite") else None
    gl = [(list(a), list(b)) for a, b in (comp_in.groups if comp_in is not None else groups)]
    n = model.n_faces
    if not gl:
        return groups, []
    rays = _Rays(model)
    cos_max = math.cos(math.radians(max_normal_angle_deg))
    nbr: list[set] = [set() for _ in range(n)]
    for i, j in np.asarray(model.adj_edges).reshape(-1, 2):
        nbr[int(i)].add(int(j))
        nbr[int(j)].add(int(i))
    blocked = {int(f) for c in (comp_in.non_bipartite if comp_in is not None else ()) for f in c}

    def side_mask(faces):
        m = np.zeros(n, bool)
        m[list(faces)] = True
        return m

    def seen(faces_own, faces_other, probe):
        pts = model.sample_points[list(probe)].reshape(-1, 3)
        nrm = model.sample_normals[list(probe)].reshape(-1, 3)
        ok, dist, _, _ = _see(rays, model, pts, nrm, side_mask(faces_own), side_mask(faces_other), cos_max)
        return ok, dist

    # each group's own thickness: median ray distance from both sides
    t_group = []
    for a, b in gl:
        ds = []
        for own, other in ((a, b), (b, a)):
            ok, dist = seen(own, other, own)
            ds.append(dist[ok])
        d = np.concatenate(ds)
        t_group.append(float(np.median(d)) if len(d) else math.nan)

    added = []
    for _ in range(int(max_passes)):
        owner = {f for a, b in gl for f in (*a, *b)}
        offers: dict[int, tuple] = {}
        for k, (a, b) in enumerate(gl):
            tk = t_group[k]
            if not math.isfinite(tk):
                continue
            near = {g for f in (*a, *b) for g in nbr[f]} - owner - blocked
            cand = sorted(near | ({h for g in near for h in nbr[g]} - owner - blocked))
            for f in cand:
                for s, (own, other) in enumerate(((a, b), (b, a))):
                    ok, dist = seen([*own, f], other, [f])
                    cov = float(np.mean(ok))
                    if cov < min_coverage:
                        continue
                    t_f = float(np.median(dist[ok]))
                    if not (min_ratio * tk <= t_f <= max_ratio * tk):
                        continue
                    if math.sqrt(cov * float(model.area[f])) < min_slenderness * t_f:
                        continue  # a boss top or a stub, not a stretch of wall
                    spread = float(np.percentile(dist[ok], 90) - np.percentile(dist[ok], 10))
                    if spread > max_spread * t_f:
                        continue
                    score = abs(math.log(t_f / tk))
                    if f not in offers or score < offers[f][0]:
                        offers[f] = (score, k, s, t_f, cov)
        if not offers:
            break
        for f in sorted(offers):
            _, k, s, t_f, cov = offers[f]
            gl[k][s].append(f)
            added.append((int(f), int(k), int(s), round(t_f, 4), round(cov, 3)))
    out = []
    for a, b in gl:
        a, b = tuple(sorted(a)), tuple(sorted(b))
        out.append((a, b) if a[0] < b[0] else (b, a))
    if comp_in is not None:
        # keep the group order (indices stay valid for reports), sides normalised
        return Composition(groups=tuple(out), non_bipartite=comp_in.non_bipartite), added
    return tuple(out), added
