"""Rule-based pipelines: classical, MidSurfer-style, Woo-style; greedy-merge stability.

Every toy-part test runs twice: on feature bundles built here from the model's own
arrays (:func:`toy_features`, exact for the axis-aligned, rectangle-faced toy parts:
box distances between face boxes, face-normal cosines, overlap by first-hit ray casting
from the area-weighted samples) and on the kit's extractor
(``midsurf_lib.features.compute_features``, skipped while it is unavailable).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from midsurf_lib.baselines import (
    ClassicalConfig,
    MidSurferConfig,
    RuleResult,
    WooConfig,
    canonical_groups,
    detect_thickness,
    greedy_merge,
    grouping_outcomes,
    pair_order,
    run,
    threshold_grid,
    to_composition,
)
from midsurf_lib.brep import model_from_shape
from midsurf_lib.compose import compose
from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import EDGE_ATTR_NAMES, PairFeatures

PIPELINES = (ClassicalConfig(), MidSurferConfig(), WooConfig())


# ----------------------------------------------------------------------------- toys


def _first_hits(orig, dirs, verts, tris):
    """Möller-Trumbore: index of the first triangle hit by each ray (-1: none)."""
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    e1, e2 = b - a, c - a
    pvec = np.cross(dirs[:, None, :], e2[None])
    det = np.einsum("tk,rtk->rt", e1, pvec)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tvec = orig[:, None, :] - a[None]
    u = np.einsum("rtk,rtk->rt", tvec, pvec) * inv
    qvec = np.cross(tvec, e1[None])
    v = np.einsum("rk,rtk->rt", dirs, qvec) * inv
    t = np.einsum("tk,rtk->rt", e2, qvec) * inv
    hit = ok & (u >= -1e-9) & (v >= -1e-9) & (u + v <= 1 + 1e-9) & (t > 1e-9)
    t = np.where(hit, t, np.inf)
    first = np.argmin(t, axis=1)
    return np.where(np.isfinite(t[np.arange(len(t)), first]), first, -1)


def toy_features(model) -> PairFeatures:
    """An exact feature bundle for axis-aligned parts with rectangular faces."""
    n = model.n_faces
    lo, hi = model.bbox[:, 0], model.bbox[:, 1]
    gap = np.maximum(0.0, np.maximum(lo[None] - hi[:, None], lo[:, None] - hi[None]))
    min_dist = np.linalg.norm(gap, axis=2)
    adj = np.asarray(model.adj_edges).reshape(-1, 2)
    min_dist[adj[:, 0], adj[:, 1]] = min_dist[adj[:, 1], adj[:, 0]] = 0.0
    np.fill_diagonal(min_dist, 0.0)
    nrm = model.sample_normals.mean(axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    cos = np.clip(nrm @ nrm.T, -1.0, 1.0)
    s = model.sample_points.shape[1]
    pts = model.sample_points.reshape(-1, 3)
    dirs = -np.repeat(nrm, s, axis=0)
    owner = np.repeat(np.arange(n), s)
    prim = _first_hits(
        pts + 1e-6 * model.diag * dirs, dirs, model.tri_vertices, model.tri_faces
    )
    overlap = np.zeros((n, n))
    hit = prim >= 0
    dst = model.tri_face_id[prim[hit]]
    np.add.at(overlap, (owner[hit], dst), 1.0 / s)
    np.fill_diagonal(overlap, 0.0)
    graph = coo_matrix(
        (np.ones(len(adj)), (adj[:, 0], adj[:, 1])), shape=(n, n)
    ).tocsr()
    hops = shortest_path(graph, directed=False, unweighted=True)
    hops = np.where(np.isfinite(hops), hops, n).astype(np.int32)
    i, j = np.triu_indices(n, 1)
    p = len(i)
    crit = np.stack(
        [
            min_dist[i, j] / model.diag,
            cos[i, j],
            np.minimum(overlap[i, j], overlap[j, i]),
            np.maximum(overlap[i, j], overlap[j, i]),
        ],
        axis=1,
    )
    edge_index = np.concatenate([adj.T, adj[:, ::-1].T], axis=1).astype(np.int64)
    return PairFeatures(
        name=model.name,
        n_faces=n,
        diag=model.diag,
        criteria=crit.astype(np.float32),
        shape=np.zeros((p, 10), np.float32),
        eta=np.zeros((p, 4), np.float32),
        node_attr=model.area[:, None].astype(np.float32),
        node_attr_names=("area",),
        edge_index=edge_index,
        edge_attr=np.zeros((edge_index.shape[1], len(EDGE_ATTR_NAMES)), np.float32),
        dist=hops,
        overlap=overlap.astype(np.float32),
        min_dist=min_dist.astype(np.float32),
    )


def _profile(cq, pts, depth=30.0):
    return cq.Workplane("XZ").polyline(pts).close().extrude(depth)


def _real_features(model):
    """The kit's feature extractor, or a skip while it is not there yet."""
    try:
        from midsurf_lib.features import FeatureConfig, compute_features

        return compute_features(model, FeatureConfig())
    except ImportError as exc:
        pytest.skip(f"midsurf_lib.features.compute_features is not available: {exc}")


@pytest.fixture(scope="module", params=["toy", "real"])
def toys(cq, request):
    """Toy parts with hand-built (``toy``) or extracted (``real``) feature bundles."""
    build = toy_features if request.param == "toy" else _real_features
    shapes = {
        "plate": cq.Workplane().box(100, 60, 2),
        "shelled_box": cq.Workplane().box(80, 60, 40).faces(">Z").shell(-2),
        # two thicknesses: 2 mm over x in [0, 60], 4 mm over [60, 100]
        "stepped": _profile(cq, [(0, 0), (100, 0), (100, 4), (60, 4), (60, 2), (0, 2)]),
        # a joggle: 2 mm, then a 3 mm overlap region, then 2 mm again
        "joggle": _profile(
            cq, [(0, 0), (40, 0), (40, 1), (70, 1), (70, 3), (30, 3), (30, 2), (0, 2)]
        ),
    }
    out = {}
    for name, wp in shapes.items():
        m = model_from_shape(wp.val().wrapped, name=name)
        out[name] = (m, build(m))
    return out


def _face(model, normal, level, axis):
    """Id of the face with outward normal ``normal`` lying on ``x[axis] == level``."""
    nrm = model.sample_normals.mean(axis=1)
    hits = [
        i
        for i in range(model.n_faces)
        if np.allclose(nrm[i], normal, atol=1e-6)
        and np.allclose(model.sample_points[i, :, axis], level, atol=1e-6)
    ]
    assert len(hits) == 1, (normal, level, hits)
    return hits[0]


def _edges(r: RuleResult) -> set:
    return {tuple(e) for e in r.edges.tolist()}


# ----------------------------------------------------------------------------- parts


@pytest.mark.parametrize("cfg", PIPELINES, ids=lambda c: type(c).__name__)
def test_plate_gives_one_group_with_the_two_big_faces(toys, cfg):
    m, f = toys["plate"]
    top, bottom = _face(m, (0, 0, 1), 1.0, 2), _face(m, (0, 0, -1), -1.0, 2)
    r = run(m, f, cfg)
    assert not r.failed
    assert _edges(r) == {(min(top, bottom), max(top, bottom))}
    assert r.accepted.all()
    assert to_composition(r).groups == (((min(top, bottom),), (max(top, bottom),)),)
    assert r.seconds >= 0


@pytest.mark.parametrize("cfg", PIPELINES, ids=lambda c: type(c).__name__)
def test_shelled_box_all_wall_pairs(toys, cfg):
    m, f = toys["shelled_box"]
    expected = set()
    for axis, half in ((0, 40.0), (1, 30.0)):
        for sgn in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sgn
            outer = _face(m, n, sgn * half, axis)
            inner = _face(m, -n, sgn * (half - 2.0), axis)
            expected.add((min(outer, inner), max(outer, inner)))
    ob, ib = _face(m, (0, 0, -1), -20.0, 2), _face(m, (0, 0, 1), -18.0, 2)
    expected.add((min(ob, ib), max(ob, ib)))
    r = run(m, f, cfg)
    assert not r.failed, r.reason
    assert _edges(r) == expected
    assert to_composition(r).groups == canonical_groups(
        ((a,), (b,)) for a, b in expected
    )
    if isinstance(cfg, MidSurferConfig):
        assert r.info["thickness"] == pytest.approx(2.0, rel=1e-3)
    if isinstance(cfg, WooConfig):
        assert (
            r.info["n_cells"] == 17
        )  # 3 x 3 x 2 grid of the inner planes, less the cavity


def test_multi_thickness_midsurfer_misses_the_non_dominant_wall(toys):
    """The documented limitation: one thickness mode, so the 4 mm wall is lost."""
    m, f = toys["stepped"]
    bottom = _face(m, (0, 0, -1), 0.0, 2)
    thin, thick = _face(m, (0, 0, 1), 2.0, 2), _face(m, (0, 0, 1), 4.0, 2)
    p_thin, p_thick = tuple(sorted((bottom, thin))), tuple(sorted((bottom, thick)))

    modes = detect_thickness(m, f)
    assert modes.values[0] == pytest.approx(2.0, rel=1e-3)  # 60 % of the opposing area
    assert np.any(np.isclose(modes.values, 4.0, rtol=1e-3))  # the second peak exists
    assert modes.weights[0] > modes.weights[1]

    ms = run(m, f, MidSurferConfig())
    assert p_thin in _edges(ms) and p_thick not in _edges(ms)
    # the classical criteria with t_wall above both thicknesses find both walls ...
    cl = run(m, f, ClassicalConfig(t_wall=5.0, tau_o=0.3))
    assert {p_thin, p_thick} <= _edges(cl)
    assert to_composition(cl).groups == canonical_groups([((bottom,), (thin, thick))])
    # ... and the constant-thickness Woo-style split misses the thick one as well
    woo = run(m, f, WooConfig())
    assert p_thick not in _edges(woo)
    # picking the second mode instead changes the result (thickness-mode selection)
    ms2 = run(m, f, MidSurferConfig(mode_rank=1, tau_o=0.3))
    assert p_thick in _edges(ms2) and p_thin not in _edges(ms2)


# ----------------------------------------------------------------------------- merge


def test_greedy_merge_rules():
    acc, g = greedy_merge([(0, 1), (1, 2), (0, 2)], 3)  # odd cycle: last pair conflicts
    assert acc.tolist() == [True, True, False] and g == [((0, 2), (1,))]
    acc, g = greedy_merge([(0, 1), (2, 3), (1, 2)], 4, merge="reject")
    assert acc.tolist() == [True, True, False] and len(g) == 2
    acc, g = greedy_merge([(0, 1), (2, 3), (1, 2)], 4, merge="merge")
    assert acc.all() and g == [((0, 2), (1, 3))]
    acc, g = greedy_merge([(1, 2), (0, 1), (2, 3)], 4, merge="reject")
    assert acc.all() and canonical_groups(g) == (((0, 2), (1, 3)),)
    with pytest.raises(MidSurfError):
        greedy_merge([(0, 5)], 3)
    with pytest.raises(MidSurfError):
        greedy_merge([(0, 1)], 3, merge="union")


pairs_st = st.lists(st.tuples(st.integers(0, 11), st.integers(0, 11)), max_size=30)


@settings(max_examples=150, deadline=None)
@given(pairs_st, st.sampled_from(["reject", "merge"]))
def test_greedy_groups_are_the_composition_of_the_accepted_pairs(pairs, merge):
    acc, groups = greedy_merge(pairs, 12, merge)
    kept = [p for p, a in zip(pairs, acc) if a]
    comp = compose(kept)
    assert comp.is_valid
    assert canonical_groups(groups) == comp.groups
    # every rejected pair conflicts with or bridges the groups built so far
    for (i, j), a in zip(pairs, acc):
        if not a and i != j:
            assert any(i in s for g in groups for s in g) and any(
                j in s for g in groups for s in g
            )


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), max_size=25),
    st.randoms(use_true_random=False),
)
def test_merge_rule_makes_bipartite_candidates_order_free(halves, rnd):
    """With ``merge="merge"`` a bipartite candidate graph gives compose()'s groups in any order."""
    pairs = [(2 * a, 2 * b + 1) for a, b in halves]  # even-odd pairs: always bipartite
    shuffled = pairs[:]
    rnd.shuffle(shuffled)
    acc, groups = greedy_merge(shuffled, 12, merge="merge")
    assert acc.all()
    assert canonical_groups(groups) == compose(pairs).groups


def test_pair_order_kinds():
    pairs = np.array([[0, 1], [0, 2], [1, 2]])
    d = np.array([3.0, 1.0, 2.0])
    om = np.array([0.2, 0.9, 0.5])
    assert pair_order("distance", pairs, d, om).tolist() == [1, 2, 0]
    assert pair_order("overlap", pairs, d, om).tolist() == [1, 2, 0]
    assert pair_order("id", pairs).tolist() == [0, 1, 2]
    assert pair_order("reverse-id", pairs).tolist() == [2, 1, 0]
    assert (
        pair_order("random:5", pairs).tolist()
        == pair_order("random", pairs, seed=5).tolist()
    )
    with pytest.raises(MidSurfError):
        pair_order("alphabetical", pairs)


def test_grouping_depends_on_order_and_thresholds(toys):
    """The joggle's support chain T1-B1, B1-T2, T2-B2 gives different groupings."""
    m, f = toys["joggle"]
    b1, b2 = _face(m, (0, 0, -1), 0.0, 2), _face(m, (0, 0, -1), 1.0, 2)
    t1, t2 = _face(m, (0, 0, 1), 2.0, 2), _face(m, (0, 0, 1), 3.0, 2)
    orders = ("distance", "id", "reverse-id", "overlap") + tuple(
        f"random:{s}" for s in range(8)
    )
    cfg = ClassicalConfig(t_wall=3.5, tau_o=0.15)
    r = run(m, f, cfg)
    assert _edges(r) == {tuple(sorted(p)) for p in ((t1, b1), (b1, t2), (t2, b2))}
    outcomes = grouping_outcomes(m, f, orders, [cfg])
    assert len(outcomes) >= 2
    assert sum(o.count for o in outcomes) == len(orders)
    got = {o.groups for o in outcomes}
    one = canonical_groups([((t1, t2), (b1, b2))])
    two = canonical_groups([((t1,), (b1,)), ((t2,), (b2,))])
    assert one in got and two in got
    # merging groups instead of rejecting the bridging pair: order no longer matters
    merged = grouping_outcomes(m, f, orders, [dataclasses.replace(cfg, merge="merge")])
    assert len(merged) == 1 and merged[0].groups == one
    # a threshold grid adds settings-dependent groupings (t_wall 2.5 or tau_o 0.5 drop B1-T2)
    grid = threshold_grid(t_wall=(2.5, 3.5), tau_o=(0.15, 0.5))
    spread = grouping_outcomes(m, f, ("distance", "random:0"), grid)
    assert sum(o.count for o in spread) == 8 and len(spread) >= 2
    assert all(o.runs and o.runs[0][0] == "classical" for o in spread)
    # dict settings and other pipelines go through the same function
    mixed = grouping_outcomes(
        m,
        f,
        ("distance",),
        [{"t_wall": 3.5, "tau_o": 0.15}, MidSurferConfig(), WooConfig()],
    )
    assert sum(o.count for o in mixed) == 3


def test_deterministic(toys):
    for name in ("shelled_box", "joggle"):
        m, f = toys[name]
        for cfg in PIPELINES + (
            ClassicalConfig(t_wall=3.5, tau_o=0.15, order="random:3"),
        ):
            a, b = run(m, f, cfg), run(m, f, cfg)
            assert np.array_equal(a.edges, b.edges) and np.array_equal(
                a.accepted, b.accepted
            )
            assert a.groups == b.groups and a.failed == b.failed
            if a.scores is not None:
                assert np.array_equal(a.scores, b.scores)
    m, f = toys["joggle"]
    orders = ("distance", "random:1", "random:2")
    assert grouping_outcomes(m, f, orders) == grouping_outcomes(m, f, orders)


def test_scores_match_edges(toys):
    m, f = toys["shelled_box"]
    for cfg in (ClassicalConfig(), MidSurferConfig()):
        r = run(m, f, cfg)
        s = r.scores
        assert (
            s.shape == (m.n_faces, m.n_faces)
            and np.allclose(s, s.T)
            and np.all(np.diag(s) == 0)
        )
        i, j = np.triu_indices(m.n_faces, 1)
        assert {(a, b) for a, b, v in zip(i, j, s[i, j]) if v >= 0.5} == _edges(r)
    assert run(m, f, WooConfig()).scores is None


# ----------------------------------------------------------------------------- failure


def test_woo_failures_are_recorded_not_raised(toys):
    m, f = toys["shelled_box"]
    r = run(m, f, WooConfig(max_cells=5))
    assert r.failed and "max_cells" in r.reason and len(r.edges) == 0 and r.groups == ()
    r = run(m, f, WooConfig(max_tools=2))
    assert r.failed and "max_tools" in r.reason
    assert not run(
        *toys["plate"], WooConfig(max_tools=0)
    ).failed  # no concave edge, no split
    out = grouping_outcomes(m, f, ("distance",), [WooConfig(max_cells=5)])
    assert len(out) == 1 and out[0].failed and out[0].groups == ()


def test_bad_input_errors(toys):
    m, f = toys["plate"]
    box, fbox = toys["shelled_box"]
    for cfg in PIPELINES:
        with pytest.raises(MidSurfError, match="faces"):
            run(box, f, cfg)  # a plate bundle for the box
    nan = dataclasses.replace(fbox)  # a fresh, valid copy, then corrupted in place
    arr = nan.min_dist.copy()
    arr[0, 3] = np.nan
    object.__setattr__(nan, "min_dist", arr)
    for cfg in PIPELINES:
        with pytest.raises(MidSurfError, match="NaN"):
            run(box, nan, cfg)
    for key, value, msg in (
        ("min_dist", -1.0, "negative"),
        ("overlap", 1.5, "outside"),
    ):
        bad = dataclasses.replace(fbox)
        arr = getattr(bad, key).copy()
        arr[1, 2] = value
        object.__setattr__(bad, key, arr)
        with pytest.raises(MidSurfError, match=msg):
            run(box, bad, MidSurferConfig())
    with pytest.raises(MidSurfError, match="expected a Model"):
        run(object(), f)
    with pytest.raises(MidSurfError):
        run(m, "not a bundle")
    with pytest.raises(MidSurfError):
        run(m, f, object())
    for bad in (
        {"tau_n": -1.0},
        {"tau_o": 1.5},
        {"t_wall": 0.0},
        {"order": "sideways"},
        {"merge": "x"},
        {"t_wall": float("nan")},
    ):
        with pytest.raises(MidSurfError):
            ClassicalConfig(**bad)
    with pytest.raises(MidSurfError):
        MidSurferConfig(tol=-0.1)
    with pytest.raises(MidSurfError):
        WooConfig(max_cells=0)
    with pytest.raises(MidSurfError):
        threshold_grid(t_wal=(1.0,))
    with pytest.raises(MidSurfError):
        grouping_outcomes(m, f, (), None)


def test_no_thickness_candidates_gives_an_empty_result(toys):
    m, f = toys["plate"]
    # a bundle with no overlaps has no thickness candidate at all
    empty = dataclasses.replace(
        f, overlap=np.zeros_like(f.overlap), criteria=np.zeros_like(f.criteria)
    )
    for cfg in (MidSurferConfig(), WooConfig()):
        r = run(m, empty, cfg)
        assert not r.failed and len(r.edges) == 0 and r.info["thickness"] is None


# ----------------------------------------------------------------------------- real features


@pytest.mark.parametrize(
    "name, n_pairs",
    [("l_bracket", 2), ("tube", 1), ("filleted_housing", 9), ("plate_with_holes", 1)],
)
def test_pipelines_on_real_features(parts, name, n_pairs):
    m = model_from_shape(parts[name].val().wrapped, name=name)
    f = _real_features(m)
    results = [run(m, f, cfg) for cfg in PIPELINES]
    for r in results:
        assert not r.failed, r.reason
        assert (
            r.edges.shape == (n_pairs, 2)
            and np.all(r.edges[:, 0] < r.edges[:, 1])
            and r.accepted.all()
        )
        assert to_composition(r).groups == compose(r.edges).groups
    assert all(np.array_equal(r.edges, results[0].edges) for r in results)
