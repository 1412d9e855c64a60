"""Entry point :func:`build_midsurface`: validation, side choice, patches, joining, report."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components

from midsurf_lib.errors import MidSurfError
from midsurf_lib.midsurface.config import MidSurfaceConfig
from midsurf_lib.midsurface.join import (
    _bridge,
    _clean,
    _components,
    _extend,
    _junction_candidates,
    _junction_gaps,
    _node_graph,
    _weld_and_stitch,
)
from midsurf_lib.midsurface.patch import (
    _face_components,
    _Gmsh,
    _group_patch,
    _Rays,
    _see,
)
from midsurf_lib.midsurface.result import GroupInfo, ShellModel, _compact, _ro, cluster_thickness

__all__ = ["build_midsurface"]


def _normalise_groups(model, groups) -> tuple[tuple, tuple]:
    skipped: tuple = ()
    if hasattr(groups, "groups") and hasattr(groups, "non_bipartite"):
        skipped = tuple(tuple(int(f) for f in c) for c in groups.non_bipartite)
        groups = groups.groups
    try:
        groups = list(groups)
    except TypeError:
        raise MidSurfError(f"{model.name}: groups must be a Composition or a sequence of (A, B) pairs") from None
    if not groups:
        raise MidSurfError(f"{model.name}: no face groups given, nothing to build")
    out, seen = [], {}
    for k, g in enumerate(groups):
        try:
            a, b = g
            a = [_as_face_id(model, f) for f in np.atleast_1d(np.asarray(a, dtype=object))]
            b = [_as_face_id(model, f) for f in np.atleast_1d(np.asarray(b, dtype=object))]
        except MidSurfError:
            raise
        except Exception:
            raise MidSurfError(f"{model.name}: group {k} is not a pair of face-id sequences: {g!r}") from None
        if not a or not b:
            raise MidSurfError(f"{model.name}: group {k} has an empty side ({len(a)} | {len(b)} faces)")
        for f in a + b:
            if f in seen:
                raise MidSurfError(f"{model.name}: face {f} appears in group {seen[f]} and group {k}")
            seen[f] = k
        if len(set(a)) != len(a) or len(set(b)) != len(b):
            raise MidSurfError(f"{model.name}: group {k} repeats a face")
        out.append((tuple(sorted(a)), tuple(sorted(b))))
    return tuple(out), skipped


def _as_face_id(model, f) -> int:
    try:
        v = float(f)
    except (TypeError, ValueError):
        raise MidSurfError(f"{model.name}: face id {f!r} is not a number") from None
    if not math.isfinite(v) or v != int(v):
        raise MidSurfError(f"{model.name}: face id {f!r} is not an integer")
    model.check_face_id(int(v))
    return int(v)


@dataclass
class _Piece:
    group: int
    nodes: np.ndarray  # [n, 3] mid-surface positions
    normals: np.ndarray  # [n, 3] unit normals (towards side A)
    tris: np.ndarray  # [m, 3]
    thick: np.ndarray  # [m]
    node_t: np.ndarray  # [n]
    faces: frozenset  # solid faces it came from (both sides)


def build_midsurface(
    model,
    groups,
    alpha: float = 0.5,
    *,
    join: bool = True,
    config: MidSurfaceConfig | None = None,
) -> ShellModel:
    """Build the shell model of a thin-walled solid from its opposing face groups.

    Parameters
    ----------
    model : midsurf_lib.brep.Model
    groups : Composition or sequence of (A, B)
        Opposing face groups (face ids). A :class:`~midsurf_lib.compose.Composition`'s
        non-bipartite components are skipped and reported in ``ShellModel.skipped``.
    alpha : float in [0, 1]
        Offset of the mid-surface between side A (0) and side B (1).
    join : bool
        Join the patches at junctions (extend, trim, weld, stitch). ``False`` leaves
        every patch trimmed to where its sides oppose, so junctions stay open.
    config : MidSurfaceConfig

    Returns
    -------
    ShellModel

    Raises
    ------
    MidSurfError
        Face ids out of range or repeated, an empty side, no groups, NaN or an alpha
        outside [0, 1], a model with non-finite geometry, or groups whose sides never
        oppose (no triangle left).
    """
    config = config or MidSurfaceConfig()
    try:
        alpha = float(alpha)
    except (TypeError, ValueError):
        raise MidSurfError(f"alpha must be a number in [0, 1], got {alpha!r}") from None
    if not (math.isfinite(alpha) and 0.0 <= alpha <= 1.0):
        raise MidSurfError(f"alpha must be a finite number in [0, 1], got {alpha!r}")
    if not np.isfinite(model.tri_vertices).all() or not np.isfinite(model.sample_points).all():
        raise MidSurfError(f"{model.name}: the model's tessellation contains NaN or infinite coordinates")
    groups, skipped = _normalise_groups(model, groups)
    clock = [time.perf_counter()]
    timings: dict = {}

    def lap(name):
        now = time.perf_counter()
        timings[name] = now - clock[0]
        clock[0] = now

    rays = _Rays(model)
    cos_max = math.cos(math.radians(config.max_normal_angle_deg))
    n_faces = model.n_faces

    # 1. side choice on the model's area samples
    choice: list = []
    failed: dict[int, str] = {}
    for k, (a, b) in enumerate(groups):
        masks = [np.zeros(n_faces, bool), np.zeros(n_faces, bool)]
        masks[0][list(a)] = True
        masks[1][list(b)] = True
        cov, ts = [], []
        for s, side in enumerate((a, b)):
            pts = model.sample_points[list(side)].reshape(-1, 3)
            nrm = model.sample_normals[list(side)].reshape(-1, 3)
            ok, dist, _, _ = _see(rays, model, pts, nrm, masks[s], masks[1 - s], cos_max)
            w = np.repeat(model.area[list(side)], model.sample_points.shape[1])
            cov.append(float(np.sum(w * ok) / np.sum(w)))
            ts.append(dist[ok])
        t_all = np.concatenate(ts)
        if len(t_all) == 0:
            failed[k] = "the sides do not oppose anywhere"
            choice.append(None)
            continue
        ncomp = [_face_components(model, a), _face_components(model, b)]
        if abs(cov[0] - cov[1]) <= config.coverage_tie:
            side = 0 if ncomp[0] <= ncomp[1] else 1
        else:
            side = 0 if cov[0] > cov[1] else 1
        choice.append((side, cov[side], cov[1 - side], float(np.median(t_all)), masks, float(np.percentile(t_all, 5))))

    if all(c is None for c in choice):
        raise MidSurfError(f"{model.name}: the sides of no group oppose anywhere ({len(groups)} group(s))")
    t_min = min(c[5] for c in choice if c is not None)
    mesh_faces = [f for (a, b), c in zip(groups, choice) if c is not None for f in (a, b)[c[0]]]
    if config.element_size is not None:
        h = float(config.element_size)
    else:
        h = config.size_per_thickness * t_min
    mesh_area = float(model.area[mesh_faces].sum())
    h = max(h, math.sqrt(2.31 * mesh_area / int(config.max_elements)))

    # 2-3. remesh chosen sides, project, trim
    lap("rays_setup_and_side_choice")
    gm = _Gmsh(model, mesh_faces, h)
    lap("gmsh_mesh")
    try:
        pieces, infos = [], []
        gm.unmeshed = []
        for k, ((a, b), ch) in enumerate(zip(groups, choice)):
            if ch is None:
                infos.append(GroupInfo(-1, 0.0, 0.0, math.nan, 0, 0, failed[k]))
                continue
            side, cov, cov_o, t_med, masks, _ = ch
            own, other = masks[side], masks[1 - side]
            gp = _group_patch(model, rays, gm, (a, b)[side], own, other, cos_max)
            if gp is None:
                infos.append(GroupInfo(side, cov, cov_o, math.nan, 0, 0, "gmsh returned no triangles for the chosen side"))
                continue
            p, n, tris, t_node, ok, hit_faces = gp
            a_s = alpha if side == 0 else 1.0 - alpha
            mid = p - (a_s * t_node)[:, None] * n
            keep = ok[tris].all(axis=1)
            tris = tris[keep]
            if side == 1:  # wind every patch with its normal towards side A
                tris = tris[:, [0, 2, 1]]
                n = -n
            if len(tris) == 0:
                infos.append(GroupInfo(side, cov, cov_o, math.nan, 0, 0, "the sides do not oppose over any mesh triangle"))
                continue
            tt = t_node[tris]
            spread = tt.max(1) - tt.min(1)
            thick = np.where(spread <= 0.1 * tt.mean(1), tt.mean(1), np.median(tt, axis=1))
            faces = frozenset((a + b))
            comps = _components(tris, len(mid))
            n_p = 0
            for c in np.unique(comps):
                sel = comps == c
                used, inv = np.unique(tris[sel], return_inverse=True)
                if len(used) < 3:
                    continue
                pieces.append(
                    _Piece(k, mid[used], n[used], inv.reshape(-1, 3), thick[sel], t_node[used], faces)
                )
                n_p += 1
            infos.append(GroupInfo(side, cov, cov_o, float(np.median(thick)), int(len(tris)), n_p))
        unmeshed = tuple(gm.unmeshed)
    finally:
        gm.close()

    lap("project_and_trim")
    if not pieces:
        reasons = "; ".join(f"group {k}: {i.status}" for k, i in enumerate(infos))
        raise MidSurfError(f"{model.name}: no mid-surface triangle was built ({reasons})")
    # 4. join, 5. gaps
    nodes = np.concatenate([pc.nodes for pc in pieces])
    normals = np.concatenate([pc.normals for pc in pieces])
    off = np.cumsum([0] + [len(pc.nodes) for pc in pieces])
    tris = np.concatenate([pc.tris + o for pc, o in zip(pieces, off)])
    thick = np.concatenate([pc.thick for pc in pieces])
    tri_piece = np.concatenate([np.full(len(pc.tris), i) for i, pc in enumerate(pieces)])
    node_piece = np.concatenate([np.full(len(pc.nodes), i) for i, pc in enumerate(pieces)])
    piece_t = np.array([np.median(pc.thick) for pc in pieces])
    pairs = _junction_candidates(model, groups, pieces)
    if join:
        nodes = _extend(nodes, normals, tris, tri_piece, node_piece, piece_t, pairs, config, h, rays)
        nodes, tris, tri_piece, thick = _weld_and_stitch(nodes, tris, tri_piece, thick, config.weld_tol * t_min)
        tris, tri_piece, thick = _bridge(nodes, tris, tri_piece, thick, pieces, piece_t, pairs, config, rays)
    else:
        nodes, tris, tri_piece, thick = _clean(nodes, tris, tri_piece, thick)
    lap("join")
    junctions = _junction_gaps(nodes, tris, tri_piece, pieces, piece_t, pairs, config, h)
    gaps = tuple(g for g in junctions if not g.connected or g.size > config.gap_tol * g.thickness)
    nodes, tris = _compact(nodes, tris)
    tri_area = 0.5 * np.linalg.norm(np.cross(nodes[tris[:, 1]] - nodes[tris[:, 0]], nodes[tris[:, 2]] - nodes[tris[:, 0]]), axis=1)
    thick = cluster_thickness(thick, tri_area, config.thickness_tol, config.thickness_rel_tol, config.max_thickness_classes)
    group_id = np.array([pieces[p].group for p in tri_piece], dtype=np.int64)
    n_comp = int(connected_components(_node_graph(tris, len(nodes)), directed=False)[0])
    lap("gaps")
    timings["total"] = sum(timings.values())
    return ShellModel(
        nodes=_ro(nodes),
        triangles=_ro(tris),
        thickness=_ro(thick.astype(float)),
        group_id=_ro(group_id),
        gaps=gaps,
        junctions=tuple(junctions),
        n_components=n_comp,
        alpha=alpha,
        config=config,
        joined=bool(join),
        groups=groups,
        group_info=tuple(infos),
        skipped=skipped,
        unmeshed_faces=unmeshed,
        element_size=float(h),
        timings=timings,
    )
