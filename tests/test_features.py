"""Pair features: criteria, shape vector, topology, cache and the build command.

Properties, not snapshots: symmetry of every pair quantity, plate thickness and
antiparallel normals, an analytic partial overlap, occlusion, curvature fractions on
four surface kinds, equivariance under a shuffled face order, cache keys and the Dask
build path.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from midsurf_lib.brep import model_from_shape, save_step
from midsurf_lib.errors import MidSurfWarning
from midsurf_lib.features import (
    CRIT_DIST,
    CRIT_NORMAL,
    CRIT_OVERLAP_MAX,
    CRIT_OVERLAP_MIN,
    FeatureConfig,
    PairFeatures,
    compute_features,
    criteria,
    pair_index,
    pair_position,
    raycast,
    route_mask,
    shape,
    topology,
)
from midsurf_lib.features.cache import (
    build_cache,
    cache_path,
    config_key,
    load_or_compute,
)

FAST = FeatureConfig(rays_per_face=256)


def _face_at(model, axis: int, value: float, normal_sign: float | None = None) -> int:
    """Planar face whose centroid has coordinate ``value`` along ``axis``."""
    hits = np.flatnonzero(np.isclose(model.centroid[:, axis], value, atol=1e-6))
    if normal_sign is not None:
        hits = [f for f in hits if np.sign(model.sample_normals[f, 0, axis]) == normal_sign]
    assert len(hits) == 1, (axis, value, hits)
    return int(hits[0])


@pytest.fixture(scope="module")
def plate(cq):
    return model_from_shape(cq.Workplane().box(100, 60, 2), name="plate")


@pytest.fixture(scope="module")
def plate_feats(plate):
    return compute_features(plate, FAST)


@pytest.fixture(scope="module")
def housing(cq):
    shp = cq.Workplane().box(80, 60, 30).edges("|Z").fillet(8).faces(">Z").shell(-2)
    shp = shp.faces("<Z").workplane().rarray(30, 20, 2, 1).hole(6)
    return model_from_shape(shp, name="housing")


@pytest.fixture(scope="module")
def housing_feats(housing):
    return compute_features(housing, FAST)


# ----------------------------------------------------------------------------- criteria


def test_plate_thickness_normal_and_overlap(plate, plate_feats):
    top, bottom = _face_at(plate, 2, 1.0), _face_at(plate, 2, -1.0)
    f = plate_feats
    assert f.min_dist[top, bottom] == pytest.approx(2.0, abs=1e-4)
    row = pair_position(top, bottom, plate.n_faces)
    c = f.criteria[row]
    assert c[CRIT_DIST] == pytest.approx(2.0 / plate.diag, rel=1e-4)
    assert c[CRIT_NORMAL] == pytest.approx(-1.0, abs=1e-5)
    assert c[CRIT_OVERLAP_MIN] > 0.995 and c[CRIT_OVERLAP_MAX] <= 1.0
    # adjacent faces touch: distance 0; their normals are perpendicular
    side = _face_at(plate, 0, 50.0)
    assert f.min_dist[top, side] == 0.0
    assert f.criteria[pair_position(top, side, plate.n_faces), CRIT_NORMAL] == pytest.approx(0.0, abs=1e-6)


def test_offset_plates_analytic_partial_overlap(cq):
    # lap joint: plate A x in [0, 60], z in [0, 2]; plate B x in [37.3, 117.3], z in [2, 4]
    a0, a1, b0, b1 = 0.0, 60.0, 37.3, 117.3
    lap = (
        cq.Workplane("XZ")
        .polyline([(a0, 0), (a1, 0), (a1, 2), (b1, 2), (b1, 4), (b0, 4), (b0, 2), (a0, 2)])
        .close()
        .extrude(-45)
    )
    m = model_from_shape(lap, name="lap")
    feats = compute_features(m, FeatureConfig())
    bottom_a = _face_at(m, 2, 0.0)
    top_b = _face_at(m, 2, 4.0)
    o = feats.overlap
    common = a1 - b0
    assert o[bottom_a, top_b] == pytest.approx(common / (a1 - a0), rel=0.02)
    assert o[top_b, bottom_a] == pytest.approx(common / (b1 - b0), rel=0.02)
    assert feats.min_dist[bottom_a, top_b] == pytest.approx(4.0, abs=1e-4)
    row = pair_position(bottom_a, top_b, m.n_faces)
    assert feats.criteria[row, CRIT_OVERLAP_MIN] == pytest.approx(min(o[bottom_a, top_b], o[top_b, bottom_a]))
    assert feats.criteria[row, CRIT_OVERLAP_MAX] == pytest.approx(max(o[bottom_a, top_b], o[top_b, bottom_a]))


def test_occluded_face_gets_no_overlap(cq):
    # C-channel: two flanges (z in [0, 2] and [10, 12]) joined by a web at x in [0, 2]
    chan = (
        cq.Workplane("XZ")
        .polyline([(0, 0), (50, 0), (50, 2), (2, 2), (2, 10), (50, 10), (50, 12), (0, 12)])
        .close()
        .extrude(-30)
    )
    m = model_from_shape(chan, name="channel")
    feats = compute_features(m, FAST)
    bottom = _face_at(m, 2, 0.0)
    lower_top = _face_at(m, 2, 2.0)
    upper_bottom = _face_at(m, 2, 10.0)
    upper_top = _face_at(m, 2, 12.0)
    o = feats.overlap
    # the bottom's rays meet the flange's own far side first, except under the web
    # (x < 2 of 50), where they run through the web to the top of the upper flange
    assert o[bottom, lower_top] == pytest.approx(48 / 50, rel=0.02)
    assert o[bottom, upper_top] == pytest.approx(2 / 50, abs=0.01)
    assert o[bottom, upper_bottom] == 0.0  # right above the bottom, but hidden behind the flange
    assert o[upper_top, upper_bottom] == pytest.approx(48 / 50, rel=0.02) and o[upper_top, lower_top] == 0.0
    # the gap faces see each other through no material: no overlap, but they are close
    assert o[lower_top, upper_bottom] == 0.0
    assert feats.min_dist[lower_top, upper_bottom] == pytest.approx(8.0, abs=1e-4)


def test_tube_walls_stay_antiparallel(cq):
    m = model_from_shape(cq.Workplane().circle(20).circle(18).extrude(30), name="tube")
    feats = compute_features(m, FAST)
    cyl = np.flatnonzero(m.surface_type == 1)
    assert len(cyl) == 2
    i, j = int(cyl[0]), int(cyl[1])
    row = pair_position(i, j, m.n_faces)
    assert feats.criteria[row, CRIT_NORMAL] < -0.999
    assert feats.criteria[row, CRIT_OVERLAP_MIN] > 0.98
    assert feats.min_dist[i, j] == pytest.approx(2.0, abs=0.05)  # chordal deflection bound


def test_embree_matches_numpy_reference(housing):
    pts, nrm, _, _ = raycast.stratified_ray_origins(
        housing.tri_vertices, housing.tri_faces, housing.tri_face_id, housing.n_faces, 16
    )
    sel = slice(0, len(pts), 7)
    o, d = pts[sel] - 1e-3 * nrm[sel], -nrm[sel]
    pe, te = raycast.first_hits(housing.tri_vertices, housing.tri_faces, o, d, backend="embree")
    pn, tn = raycast.first_hits(housing.tri_vertices, housing.tri_faces, o, d, backend="numpy")
    fe, fn = housing.tri_face_id[pe], housing.tri_face_id[pn]
    assert np.mean(fe == fn) > 0.995  # ties on shared triangle edges may differ
    ok = fe == fn
    assert np.allclose(te[ok], tn[ok], atol=1e-3)


def test_distance_never_underestimates_and_refines(housing, housing_feats):
    d = housing_feats.min_dist
    n = housing.n_faces
    # every value is a distance between points of the two faces: >= exact mesh distance,
    # which brute force over all sample and vertex points bounds from above
    ref, _ = criteria.min_face_distance(housing, None, refine_radius=10.0, refine_points=10_000)
    assert np.all(d >= ref * (1 - 1e-5) - 1e-9)  # float32 storage
    iu, ju = np.triu_indices(n, 1)
    close = ref[iu, ju] < 0.1 * housing.diag
    assert np.percentile((d - ref)[iu, ju][close], 95) < 1e-3 * housing.diag


def test_point_triangle_distance_regions():
    a, b, c = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]])
    cases = {(0.2, 0.2, 3.0): 3.0, (-1.0, -1.0, 0.0): np.sqrt(2), (2.0, 0.0, 0.0): 1.0, (1.0, 1.0, 0.0): np.sqrt(0.5)}
    for p, want in cases.items():
        got = criteria.point_triangle_distance(np.array([p]), a, b, c)[0]
        assert got == pytest.approx(want)


# -------------------------------------------------------------------------------- shape


def test_curvature_fractions(cq):
    solids = {
        "plane": (cq.Workplane().box(10, 10, 10), 0, (0.0, 0.0)),
        "cylinder": (cq.Workplane().circle(10).extrude(20), 1, (0.0, 0.0)),
        "sphere": (cq.Workplane().sphere(10), 3, (1.0, 0.0)),
        # a waisted spool: revolving an arc that bulges towards the axis gives the inner
        # half of a torus, a saddle (K < 0) everywhere
        "saddle": (
            cq.Workplane("XZ").moveTo(0, 0).lineTo(10, 0).threePointArc((6, 5), (10, 10)).lineTo(0, 10).close()
            .revolve(360, (0, 0, 0), (0, 1, 0)),
            None,
            (0.0, 1.0),
        ),
    }
    for name, (solid, stype, (want_pos, want_neg)) in solids.items():
        m = model_from_shape(solid, name=name)
        desc = shape.face_shape_descriptors(m)
        if stype is None:  # the curved face of the spool: the non-planar one
            faces = np.flatnonzero(m.surface_type != 0)
        else:
            faces = np.flatnonzero(m.surface_type == stype)
        assert len(faces) >= 1, name
        for f in faces:
            assert desc["gauss_pos"][f] == pytest.approx(want_pos, abs=0.01), name
            assert desc["gauss_neg"][f] == pytest.approx(want_neg, abs=0.01), name
            assert desc["has_surface"][f]


def test_shape_vector_bounds_and_availability(housing, housing_feats):
    x = housing_feats.shape
    assert x.shape == (housing.n_pairs, 10)
    assert np.all((x >= 0) & (x <= 1))
    pairs = pair_index(housing.n_faces)
    inner = housing.n_inner_loops > 0
    want = inner[pairs[:, 0]] & inner[pairs[:, 1]]
    assert np.array_equal(x[:, 9].astype(bool), want)
    assert np.all(x[~want, 4:6] == 0)  # unavailable inner-loop evidence is not agreement
    i, j = pairs[:, 0], pairs[:, 1]
    ratio = np.minimum(housing.area[i], housing.area[j]) / np.maximum(housing.area[i], housing.area[j])
    assert np.allclose(x[:, 6], ratio, atol=1e-6)


# ----------------------------------------------------------------------------- topology


def test_topology_distances_routes_and_eta(housing, housing_feats):
    f = housing_feats
    n = housing.n_faces
    assert f.dist.dtype == np.int32 and np.array_equal(f.dist, f.dist.T)
    assert np.all(np.diag(f.dist) == 0)
    e = housing.adj_edges
    assert np.all(f.dist[e[:, 0], e[:, 1]] == 1)
    pairs = pair_index(n)
    sizes = route_mask(f.dist, pairs).sum(1)
    assert np.allclose(f.eta[:, 2], sizes / n)
    assert np.all(f.eta[f.dist[pairs[:, 0], pairs[:, 1]] == 1, 2] == 0)  # adjacent: empty routes
    assert np.all((f.eta >= 0) & (f.eta <= 1))
    assert f.edge_index.shape == (2, 2 * len(e)) and f.edge_attr.shape == (2 * len(e), 4)
    assert np.allclose(f.edge_attr[:, :3].sum(1), 1)
    assert f.node_attr.shape == (n, len(topology.NODE_ATTR_NAMES))


def test_cross_component_sentinel():
    d = topology.hop_distances(4, np.array([[0, 1], [2, 3]]))
    assert d[0, 2] == 4 and d[0, 1] == 1
    r = topology.route_sizes(d)
    assert np.all(r == 0)
    eta = topology.eta_features(d, np.array([[0, 1], [2, 3]]), r, pair_index(4))
    assert eta[pair_position(0, 2, 4), 0] == 1.0


def test_route_sizes_on_a_cycle():
    # 6-cycle: opposite nodes have two shortest routes covering the 4 other nodes
    e = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5], [0, 5]])
    d = topology.hop_distances(6, e)
    r = topology.route_sizes(d)
    assert r[0, 3] == 4 and r[0, 2] == 1 and r[0, 1] == 0
    assert np.array_equal(r[np.triu_indices(6, 1)], route_mask(d, pair_index(6)).sum(1))


# ---------------------------------------------------------------- symmetry, permutation


def test_every_pair_feature_is_symmetric(housing):
    n = housing.n_faces
    pairs = pair_index(n)
    swapped = pairs[:, ::-1]
    mats = criteria.criteria_matrices(housing, rays_per_face=FAST.rays_per_face)
    for key in ("min_dist", "normal"):
        assert np.array_equal(mats[key], mats[key].T), key
    o = mats["overlap"]
    i, j = swapped[:, 0], swapped[:, 1]
    crit_swapped = np.stack(
        [mats["min_dist"][i, j] / housing.diag, mats["normal"][i, j], np.minimum(o[i, j], o[j, i]), np.maximum(o[i, j], o[j, i])],
        axis=1,
    )
    assert np.array_equal(crit_swapped, mats["criteria"])
    desc = shape.face_shape_descriptors(housing)
    assert np.array_equal(shape.shape_vectors(desc, pairs), shape.shape_vectors(desc, swapped))
    d = topology.hop_distances(n, housing.adj_edges)
    r = topology.route_sizes(d)
    assert np.array_equal(r, r.T)
    assert np.array_equal(
        topology.eta_features(d, housing.adj_edges, r, pairs), topology.eta_features(d, housing.adj_edges, r, swapped)
    )


def _permuted(model, perm):
    """The same solid with face ``k`` renamed ``inv[k]`` (new face ``a`` is old ``perm[a]``)."""
    inv = np.argsort(perm)
    per_face = [
        "surface_type", "area", "centroid", "bbox", "uv_points", "uv_normals", "uv_mask", "uv_gauss", "uv_mean",
        "sample_points", "sample_normals", "outer_edge_types", "n_outer_edges", "n_inner_loops", "n_inner_edges",
        "outer_length", "inner_length", "self_adjacent",
    ]
    new = {k: getattr(model, k)[perm] for k in per_face}
    e = inv[model.adj_edges]
    flip = e[:, 0] > e[:, 1]
    e[flip] = e[flip][:, ::-1]
    order = np.lexsort((e[:, 1], e[:, 0]))
    new.update(
        adj_edges=e[order], adj_convexity=model.adj_convexity[order], adj_dihedral=model.adj_dihedral[order],
        adj_length=model.adj_length[order], tri_face_id=inv[model.tri_face_id],
    )
    return dataclasses.replace(model, **new)


def test_shuffled_face_order_permutes_features(housing, housing_feats):
    n = housing.n_faces
    perm = np.random.default_rng(0).permutation(n)
    g = compute_features(_permuted(housing, perm), FAST)
    f = housing_feats
    pairs = pair_index(n)
    rows = pair_position(perm[pairs[:, 0]], perm[pairs[:, 1]], n)  # new pair -> old row
    assert np.allclose(g.criteria, f.criteria[rows], atol=1e-5)
    assert np.array_equal(g.shape, f.shape[rows])
    assert np.allclose(g.eta, f.eta[rows])
    assert np.array_equal(g.dist, f.dist[np.ix_(perm, perm)])
    assert np.allclose(g.overlap, f.overlap[np.ix_(perm, perm)], atol=1e-5)
    assert np.allclose(g.node_attr, f.node_attr[perm], atol=1e-6)


# ------------------------------------------------------------------------ cache and CLI


@pytest.fixture(scope="module")
def step_dir(tmp_path_factory, cq):
    root = tmp_path_factory.mktemp("steps")
    save_step(cq.Workplane().box(40, 30, 2), root / "plate.step")
    save_step(cq.Workplane().box(40, 30, 20).faces(">Z").shell(-2), root / "box.step")
    save_step(cq.Workplane().circle(10).circle(8).extrude(15), root / "tube.step")
    return root


def test_cache_roundtrip_and_keys(step_dir, tmp_path):
    step = step_dir / "plate.step"
    f1 = load_or_compute(step, tmp_path, FAST)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and files[0].name.endswith(f"-{config_key(FAST)}.npz")
    f2 = load_or_compute(step, tmp_path, FAST)
    for key in ("criteria", "shape", "eta", "node_attr", "dist", "overlap", "min_dist", "face_width", "patch_width", "gauge"):
        assert np.array_equal(getattr(f1, key), getattr(f2, key))
    # a plain plate has no tangent edges: every face is its own patch
    np.testing.assert_array_equal(f1.patch_width, f1.face_width)
    assert f2.config_key == config_key(FAST) and isinstance(f2, PairFeatures)
    other = FeatureConfig(rays_per_face=128)
    assert config_key(other) != config_key(FAST)
    load_or_compute(step, tmp_path, other)
    assert len(list(tmp_path.glob("*.npz"))) == 2
    files[0].write_bytes(b"truncated")  # a broken entry is recomputed, not trusted, and the user is told
    with pytest.warns(MidSurfWarning, match="not a readable feature bundle.*rebuilding the cache entry"):
        f3 = load_or_compute(step, tmp_path, FAST)
    assert np.array_equal(f3.criteria, f1.criteria)


def test_build_on_local_dask_cluster_and_cli(step_dir, tmp_path):
    import argparse

    from dask.distributed import Client, LocalCluster

    from midsurf_lib.cli import features as cli

    paths = sorted(step_dir.glob("*.step"))
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            res = build_cache(paths, tmp_path / "dask", FAST, scheduler=client, progress=False)
        assert all(not r.error for r in res) and [Path(r.step) for r in res] == paths
        assert all(Path(r.cache).exists() for r in res)
        # the command line, pointed at the same cluster by address
        parser = argparse.ArgumentParser()
        cli.register(parser.add_subparsers(dest="cmd"))
        args = parser.parse_args(
            ["features", "build", str(step_dir), "--cache", str(tmp_path / "cli"), "--scheduler", cluster.scheduler_address,
             "--rays-per-face", "256", "--quiet"]
        )
        assert args.func(args) == 0
    assert len(list((tmp_path / "cli").glob("*.npz"))) == len(paths)
    f = PairFeatures.load(next((tmp_path / "cli").glob("*.npz")))
    f.validate()


def test_build_reports_bad_files(step_dir, tmp_path):
    bad = tmp_path / "broken.step"
    bad.write_text("not a step file")
    res = build_cache([step_dir / "plate.step", bad], tmp_path / "c", FAST, jobs=1, progress=False)
    assert not res[0].error and "not a STEP file" in res[1].error
    assert cache_path(tmp_path / "c", "x" * 16, "k").name == "xxxxxxxxxxxxxxxx-k.npz"
