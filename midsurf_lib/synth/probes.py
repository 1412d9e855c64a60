"""Thin profiles and probe points: parts whose groups are stated by points, not face ids.

A *probe* is a point in the interior of a face; :func:`probe_faces` maps probes to the
canonical face ids of a loaded model, so a part's expected groups do not depend on the
order in which OCCT numbers its faces. The profile builders are shared by the fixed
sanity parts (:mod:`midsurf_lib.realbench.sanity`) and the random ``synth-3`` canonical
family (:mod:`midsurf_lib.synth.canonical`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["bend_probes", "leg_probes", "open_profile", "probe_faces"]


def open_profile(points, radius=0.0, t=2.0, depth=60.0):
    """A sheet of thickness ``t`` along an open centre line in the XZ plane, extruded in -Y.

    Built as a closed outline (the centre line offset by +-t/2 on both sides) so sharp
    profiles have sharp inner and outer corners; ``radius`` > 0 bends each corner with an
    inner radius ``radius`` (outer ``radius + t``).
    """
    import cadquery as cq

    pts = [cq.Vector(x, 0, z) for x, z in points]
    wire = cq.Wire.makePolygon(pts)
    if radius > 0:
        wire = wire.fillet2D(radius + t / 2, wire.Vertices()[1:-1])
    outline = wire.offset2D(t / 2, "intersection" if radius == 0 else "arc")
    face = cq.Face.makeFromWires(outline[0])
    solid = cq.Solid.extrudeLinear(face, cq.Vector(0, -depth, 0))
    return cq.Workplane("XY").add(solid)


def leg_probes(points, t=2.0, y=-30.0):
    """Probe groups of each straight leg of an open profile (midpoint, both sides)."""
    out = []
    for (x0, z0), (x1, z1) in zip(points[:-1], points[1:]):
        d = np.array([x1 - x0, z1 - z0], float)
        d /= np.linalg.norm(d)
        nrm = np.array([-d[1], d[0]])
        mx, mz = (x0 + x1) / 2, (z0 + z1) / 2
        a = (mx + nrm[0] * t / 2, y, mz + nrm[1] * t / 2)
        b = (mx - nrm[0] * t / 2, y, mz - nrm[1] * t / 2)
        out.append(((a,), (b,)))
    return tuple(out)


def bend_probes(points, radius, t=2.0, y=-30.0):
    """Probe groups of each bend (inner and outer cylinder, at the arc's middle)."""
    out = []
    for p0, p1, p2 in zip(points[:-2], points[1:-1], points[2:]):
        p0, p1, p2 = (np.array(p, float) for p in (p0, p1, p2))
        u = (p0 - p1) / np.linalg.norm(p0 - p1)
        v = (p2 - p1) / np.linalg.norm(p2 - p1)
        half = np.arccos(np.clip(u @ v, -1, 1)) / 2
        bis = (u + v) / np.linalg.norm(u + v)
        rc = radius + t / 2  # centre-line radius
        centre = p1 + bis * rc / np.sin(half)
        mid = centre - bis * rc
        outward = -bis
        a = mid + outward * t / 2
        b = mid - outward * t / 2
        out.append((((a[0], y, a[1]),), ((b[0], y, b[1]),)))
    return tuple(out)


def probe_faces(model, points) -> list[int]:
    """Canonical id of the face nearest to each probe point (on the tessellation)."""
    from midsurf_lib.features.criteria import point_triangle_distance

    v, t = model.tri_vertices, model.tri_faces
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    out = []
    for p in points:
        d = point_triangle_distance(np.broadcast_to(np.asarray(p, float), a.shape), a, b, c)
        out.append(int(model.tri_face_id[int(np.argmin(d))]))
    return out
