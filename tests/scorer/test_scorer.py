"""MidSurfNet: symmetry, equivariance, initialisation, bounds, ablations, exact pooling."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from midsurf_lib.errors import MidSurfError
from midsurf_lib.features.bundle import (
    PairFeatures,
    pair_index,
    pair_position,
    route_mask,
)
from midsurf_lib.scorer import (
    ABLATIONS,
    MidSurfNet,
    ScorerConfig,
    ScorerInput,
    predict,
    route_max_index,
)
from midsurf_lib.train import synthetic_model

CFG = ScorerConfig(node_attr_dim=8)


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(prev)


def _model(cfg=CFG, seed=0):
    torch.manual_seed(seed)
    return MidSurfNet(cfg)


def _randomise(net, scale=1.0, seed=1):
    """Move every parameter away from its special initialisation."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in net.parameters():
            p.add_(scale * torch.randn(p.shape, generator=g))
    return net


def permute_features(f: PairFeatures, perm: np.ndarray) -> PairFeatures:
    """Relabel faces: new face ``a`` is old face ``perm[a]``."""
    n = f.n_faces
    inv = np.empty(n, np.int64)
    inv[perm] = np.arange(n)
    pairs = pair_index(n)
    old = pair_position(perm[pairs[:, 0]], perm[pairs[:, 1]], n)
    return PairFeatures(
        name=f.name, n_faces=n, diag=f.diag, criteria=f.criteria[old], shape=f.shape[old], eta=f.eta[old],
        node_attr=f.node_attr[perm], node_attr_names=f.node_attr_names, edge_index=inv[f.edge_index],
        edge_attr=f.edge_attr, dist=f.dist[np.ix_(perm, perm)], overlap=f.overlap[np.ix_(perm, perm)],
        min_dist=f.min_dist[np.ix_(perm, perm)],
    )  # fmt: skip


def _matrix(net, f):
    with torch.no_grad():
        s = net(f).s.double().numpy()
    m = np.zeros((f.n_faces, f.n_faces))
    iu = np.triu_indices(f.n_faces, 1)
    m[iu] = s
    m.T[iu] = s
    return m


# ---------------------------------------------------------------------- structure


def test_output_fields_and_dims():
    f, _ = synthetic_model(11, seed=3)
    out = _model()(f)
    p = f.n_pairs
    for key in ("s", "g", "u", "a", "v", "b", "r", "omega", "rho"):
        assert getattr(out, key).shape == (p,), key
    assert CFG.topo_pair_dim == 484 and CFG.gate_in_dim == 6
    assert _model().topo_mlp[0].in_features == 484


def test_ablation_rows_are_the_papers():
    assert list(ABLATIONS) == [
        "W/O Criterion", "W/O Shape", "Geometry Stream Only", "W/O Topology GNN", "W/O Endpoint Relation",
        "W/O Shortest-Route", "W/O Structural Statistics", "W/O R_topo", "Topology Stream Only",
        "Global Fusion", "Full Model",
    ]  # fmt: skip
    assert ABLATIONS["W/O Endpoint Relation"].topo_pair_dim == 484 - 288
    assert ABLATIONS["W/O Shortest-Route"].topo_pair_dim == 484 - 192
    assert ABLATIONS["W/O Structural Statistics"].topo_pair_dim == 480
    assert ABLATIONS["W/O R_topo"].gate_in_dim == 5


@pytest.mark.parametrize("name", list(ABLATIONS))
def test_each_ablation_forward_backward(name):
    cfg = replace(ABLATIONS[name], node_attr_dim=8)
    f, _ = synthetic_model(10, seed=5)
    net = _randomise(_model(cfg), scale=0.3)
    out = net(f)
    loss = out.s.square().mean()
    for extra in (out.g, out.u, out.a):
        if extra is not None:
            loss = loss + extra.square().mean()
    loss.backward()
    grads = [p.grad for p in net.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    if not cfg.topology_stream:
        assert out.u is None and out.omega is None and torch.equal(out.s, out.g)
    if not cfg.geometry_stream:
        assert out.g is None and out.a is None and torch.equal(out.s, out.u)
    if cfg.geometry_stream and not cfg.use_shape:
        assert out.a is None and torch.equal(out.g, out.b)
    if cfg.fused and cfg.fusion == "global":
        assert torch.all(out.omega == out.omega[0])
    if cfg.topology_stream and not cfg.use_rho:
        assert out.rho is None
    if cfg.topology_encoder == "mlp":
        assert not any("lin_msg" in k for k in net.state_dict())


def test_w_o_topology_gnn_ignores_the_graph():
    cfg = replace(ABLATIONS["W/O Topology GNN"], node_attr_dim=8, use_route=False, use_eta=False)
    f, _ = synthetic_model(9, seed=2)
    net = _randomise(_model(cfg), 0.3)
    g, _ = synthetic_model(9, seed=7)  # other graph, other pair features
    mixed = PairFeatures(
        name="x", n_faces=9, diag=1.0, criteria=f.criteria, shape=f.shape, eta=f.eta, node_attr=f.node_attr,
        node_attr_names=f.node_attr_names, edge_index=g.edge_index, edge_attr=g.edge_attr, dist=g.dist,
        overlap=f.overlap, min_dist=f.min_dist,
    )  # fmt: skip
    with torch.no_grad():
        assert torch.allclose(net(f).u, net(mixed).u)


# ------------------------------------------------------------------- symmetries


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_permutation_equivariance(seed):
    f, _ = synthetic_model(13, seed=seed)
    net = _randomise(_model(seed=seed), scale=0.2, seed=seed)
    perm = np.random.default_rng(seed).permutation(f.n_faces)
    m = _matrix(net, f)
    mp = _matrix(net, permute_features(f, perm))
    np.testing.assert_allclose(mp, m[np.ix_(perm, perm)], atol=1e-5)


def test_exchanging_two_faces():
    """Swapping faces i and j maps s_ij onto itself (pair exchange invariance)."""
    f, _ = synthetic_model(8, seed=4)
    net = _randomise(_model(), 0.2)
    perm = np.arange(8)
    perm[[2, 6]] = perm[[6, 2]]
    m, mp = _matrix(net, f), _matrix(net, permute_features(f, perm))
    assert abs(m[2, 6] - mp[2, 6]) < 1e-5
    np.testing.assert_allclose(mp, m[np.ix_(perm, perm)], atol=1e-5)


def test_predict_matrix_and_edges():
    f, _ = synthetic_model(9, seed=1)
    net = _randomise(_model(), 0.2)
    P, edges = predict(net, f, theta=0.5)
    assert P.shape == (9, 9) and np.allclose(P, P.T) and np.all(np.diag(P) == 0)
    iu = np.triu_indices(9, 1)
    expect = pair_index(9)[P[iu] >= 0.5]
    assert np.array_equal(edges, expect)
    _, none = predict(net, f, theta=1.1)
    assert none.shape == (0, 2)


# --------------------------------------------------------------- initialisation


def test_initialisation_gate_shape_and_amplitudes():
    f, _ = synthetic_model(12, seed=0)
    net = _model()
    out = net(f)
    assert torch.allclose(out.omega, torch.full_like(out.omega, 1 / (1 + np.exp(3.0))))
    assert abs(float(out.omega[0].detach()) - 0.0474) < 1e-3
    assert torch.all(out.a == 0) and torch.all(out.r == 0)  # zero shape head: a = 0, q = 0, r = 0
    assert torch.equal(out.g, out.b)
    # conditional amplitudes start at 0.05 for any input
    x = torch.randn(20, net.cond_mlp[0].in_features)
    assert torch.allclose(torch.sigmoid(net.cond_mlp(x)), torch.full((20, 2), 0.05))
    # reset_parameters restores the special initialisation
    _randomise(net)
    net.reset_parameters()
    out2 = net(f)
    assert torch.all(out2.r == 0) and torch.allclose(out2.omega, out.omega)


def test_correction_is_bounded_and_needs_availability():
    f, _ = synthetic_model(16, seed=8)
    with torch.no_grad():  # float32 tanh/sigmoid saturate to exactly 1 for huge weights
        assert float(_randomise(_model(), scale=5.0)(f).r.abs().max()) <= 1.0
        out = _randomise(_model(), scale=0.5)(f)
    assert float(out.r.abs().max()) < 1.0
    assert torch.all(out.r[out.v == 0] == 0)
    assert float(out.r.abs().max()) > 0
    assert torch.allclose(out.g, out.b + out.r)
    v = torch.as_tensor(f.shape[:, 7:10]).amax(1)
    assert torch.equal(out.v, v)


def test_gate_interpolates():
    f, _ = synthetic_model(10, seed=9)
    with torch.no_grad():
        out = _randomise(_model(), 0.2)(f)
    assert torch.all((out.omega > 0) & (out.omega < 1))
    assert torch.allclose(out.s, (1 - out.omega) * out.g + out.omega * out.u, atol=1e-5)


# --------------------------------------------------------------------- pooling


def _brute_route_max(t: np.ndarray, dist: np.ndarray):
    n = dist.shape[0]
    pairs = pair_index(n)
    m = route_mask(dist, pairs)
    val = np.zeros((len(pairs), t.shape[1]), t.dtype)
    idx = np.full((len(pairs), t.shape[1]), n)
    mean = np.zeros_like(val)
    for c in range(len(pairs)):
        ks = np.nonzero(m[c])[0]
        if len(ks):
            val[c] = t[ks].max(0)
            idx[c] = ks[np.argmax(t[ks], 0)]  # first maximiser = smallest id
            mean[c] = t[ks].mean(0)
    return val, idx, mean, m


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_route_max_index_is_exact(seed):
    f, _ = synthetic_model(17, seed=seed)
    rng = np.random.default_rng(seed)
    t = rng.normal(size=(17, 6)).astype(np.float32)
    t[3, :3] = t[11, :3]  # exact ties go to the smaller id
    t[5, 3:] = -0.0
    _, idx, _, _ = _brute_route_max(t, f.dist)
    got = route_max_index(torch.as_tensor(t), torch.as_tensor(f.dist), torch.as_tensor(f.edge_index), torch.arange(17))
    pairs = pair_index(17)
    sel = got[pairs[:, 0], pairs[:, 1]].numpy()
    val = np.concatenate([t, np.zeros((1, 6), np.float32)])
    brute_val, _, _, _ = _brute_route_max(t, f.dist)
    np.testing.assert_array_equal(np.take_along_axis(val, sel, 0), brute_val)
    untied = ~np.isin(sel, [3, 11, 5])
    np.testing.assert_array_equal(sel[untied], idx[untied])
    # symmetric: row j, column i gives the same set
    np.testing.assert_array_equal(got[pairs[:, 1], pairs[:, 0]].numpy(), sel)


def test_topo_pair_feature_matches_brute_force_and_chunking():
    f, _ = synthetic_model(15, seed=6)
    net = _randomise(_model(), 0.2)
    from midsurf_lib.scorer import ScorerInput

    inp = ScorerInput.from_features(f)
    with torch.no_grad():
        t = net.encode(inp)
        t_pad = torch.cat([t, torch.zeros(1, t.shape[1])])
        z = net._topo_pair(t_pad, inp, 0, 14, slice(0, f.n_pairs)).numpy()
    tn = t.numpy()
    val, _, mean, m = _brute_route_max(tn, f.dist)
    pairs = pair_index(15)
    ti, tj = tn[pairs[:, 0]], tn[pairs[:, 1]]
    expect = np.concatenate([ti + tj, np.abs(ti - tj), ti * tj, mean, val, f.eta], axis=1)
    assert z.shape == (f.n_pairs, 484)
    np.testing.assert_allclose(z, expect, atol=1e-5)
    assert (~m.any(1)).sum() > 0  # some empty route sets (adjacent / cross-component) are zeros
    # block decoding does not change the scores
    small = MidSurfNet(replace(CFG, pair_chunk=5, route_rows_budget=30))
    small.load_state_dict(net.state_dict())
    with torch.no_grad():
        assert torch.allclose(net(f).s, small(f).s, atol=1e-6)


def test_max_pool_gradient_reaches_the_argmax():
    f, _ = synthetic_model(12, seed=3)
    net = _model()
    inp = ScorerInput.from_features(f)
    t = torch.randn(12, 96, requires_grad=True)
    t_pad = torch.cat([t, torch.zeros(1, 96)])
    z = net._topo_pair(t_pad, inp, 0, 11, slice(0, f.n_pairs))
    z[:, 384:480].sum().backward()  # the max-pooled block
    _, idx, _, _ = _brute_route_max(t.detach().numpy(), f.dist)
    expect = np.zeros((13, 96))
    np.add.at(expect, (idx, np.broadcast_to(np.arange(96), idx.shape)), 1.0)
    np.testing.assert_allclose(t.grad.numpy(), expect[:12])


# ---------------------------------------------------------------- edge cases


@pytest.mark.parametrize("n", [1, 2, 3])
def test_tiny_models(n):
    f, _ = synthetic_model(n, seed=0)
    out = _model()(f)
    assert out.s.shape == (n * (n - 1) // 2,)
    P, _ = predict(_model(), f, 0.5)
    assert P.shape == (n, n)


def test_graph_without_edges():
    f, _ = synthetic_model(6, seed=0)
    bare = PairFeatures(
        name="bare", n_faces=6, diag=1.0, criteria=f.criteria, shape=f.shape, eta=f.eta, node_attr=f.node_attr,
        node_attr_names=f.node_attr_names, edge_index=np.zeros((2, 0), np.int64), edge_attr=np.zeros((0, 4), np.float32),
        dist=np.where(np.eye(6, dtype=bool), 0, 6).astype(np.int32), overlap=f.overlap, min_dist=f.min_dist,
    )  # fmt: skip
    out = _model()(bare)
    assert torch.isfinite(out.s).all()


def test_nan_input_raises():
    f, _ = synthetic_model(6, seed=0)
    inp = ScorerInput.from_features(f)
    bad = replace(inp, criteria=inp.criteria.clone())
    bad.criteria[3, 1] = float("nan")
    with pytest.raises(MidSurfError, match="criteria"):
        _model()(bad)
    bad = replace(inp, node_attr=inp.node_attr.clone())
    bad.node_attr[0, 0] = float("inf")
    with pytest.raises(MidSurfError, match="node_attr"):
        _model()(bad)


def test_wrong_attribute_width_raises():
    f, _ = synthetic_model(6, seed=0, n_attr=5)
    with pytest.raises(MidSurfError, match="node_attr"):
        _model()(f)


def test_config_validation_and_round_trip():
    with pytest.raises(MidSurfError):
        ScorerConfig(geometry_stream=False, topology_stream=False)
    with pytest.raises(MidSurfError):
        ScorerConfig(fusion="mean")
    with pytest.raises(MidSurfError):
        ScorerConfig.from_dict({"bogus": 1})
    for cfg in ABLATIONS.values():
        assert ScorerConfig.from_dict(cfg.to_dict()) == cfg


def test_real_feature_bundle_contract():
    """A bundle from the real feature pipeline scores with the default config."""
    cq = pytest.importorskip("cadquery")
    from midsurf_lib.brep import model_from_shape
    from midsurf_lib.features import compute_features
    from midsurf_lib.features.topology import NODE_ATTR_NAMES

    assert ScorerConfig().node_attr_dim == len(NODE_ATTR_NAMES)
    feats = compute_features(model_from_shape(cq.Workplane().box(40, 30, 2).faces(">Z").workplane().hole(8)))
    net = _randomise(_model(ScorerConfig()), 0.2)
    out = net(feats)
    assert out.s.shape == (feats.n_pairs,) and torch.isfinite(out.s).all()
    P, _ = predict(net, feats, 0.5)
    assert np.allclose(P, P.T)


@settings(max_examples=40, deadline=None)
@given(
    st.integers(2, 11).flatmap(
        lambda n: st.tuples(
            st.just(n),
            st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=2 * n),
            st.integers(0, 2**16),
        )
    )
)
def test_route_pooling_exact_on_random_graphs(case):
    """Mean and max over all shortest routes equal brute force on arbitrary graphs."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import shortest_path

    from midsurf_lib.scorer.routes import _decode_keys, _route_max_keys, _route_mean

    n, edges, seed = case
    e = np.array(sorted({(min(a, b), max(a, b)) for a, b in edges if a != b}), dtype=np.int64).reshape(-1, 2)
    ei = np.concatenate([e.T, e[:, ::-1].T], axis=1)
    if len(e):
        dist = shortest_path(csr_matrix((np.ones(ei.shape[1]), (ei[0], ei[1])), shape=(n, n)), unweighted=True)
    else:
        dist = np.where(np.eye(n, dtype=bool), 0.0, np.inf)
    dist[~np.isfinite(dist)] = n
    dist = dist.astype(np.int32)
    t = np.random.default_rng(seed).normal(size=(n, 3)).astype(np.float32)
    val, _, mean, _ = _brute_route_max(t, dist)
    tt, dd = torch.as_tensor(t), torch.as_tensor(dist)
    pairs = torch.as_tensor(pair_index(n))
    pi, pj = pairs[:, 0], pairs[:, 1]
    keys = _route_max_keys(tt, dd, torch.as_tensor(ei), torch.arange(n - 1))
    sel = _decode_keys(keys.index_select(0, pi * n + pj), n)
    got = torch.gather(torch.cat([tt, torch.zeros(1, 3)]), 0, sel).numpy()
    np.testing.assert_array_equal(got, val)
    np.testing.assert_allclose(_route_mean(tt, dd, pi, pj, 0, n - 1).numpy(), mean, atol=1e-5)


# ------------------------------------------------- fast decode == frozen reference


def _reference_outputs(net, inp):
    """Frozen copy of the pre-optimisation decode: materialise ``z`` (dense route-mean
    mask, packed-key max recursion), apply the whole ``topo_mlp``, then the gate."""
    from midsurf_lib.features.bundle import SHAPE_AVAIL
    from midsurf_lib.scorer.routes import (
        _decode_keys,
        _route_max_keys,
        _route_mean,
        _row_blocks,
    )

    cfg = net.config
    n = inp.n_faces
    tokens = net.encode(inp) if cfg.topology_stream else None
    acc = {k: [] for k in ("s", "g", "u", "a", "v", "b", "r", "omega", "rho")}
    start = 0
    for i0, i1 in _row_blocks(n, cfg.pair_chunk, cfg.route_rows_budget):
        c = sum(n - 1 - i for i in range(i0, i1))
        sl = slice(start, start + c)
        start += c
        out = {}
        if cfg.geometry_stream:
            out["g"], out["b"], out["a"], out["v"], out["r"] = net._geometry(inp.criteria[sl], inp.shape[sl])
        else:
            out["v"] = inp.shape[sl][:, SHAPE_AVAIL].amax(dim=-1)
        if cfg.topology_stream:
            t = tokens
            t_pad = torch.cat([t, t.new_zeros(1, t.shape[1])])
            rows = torch.arange(i0, i1)
            pi = torch.repeat_interleave(rows, n - 1 - rows)
            pj = torch.cat([torch.arange(i + 1, n) for i in range(i0, i1)])
            parts = []
            if cfg.use_endpoint:
                ti, tj = t[pi], t[pj]
                parts += [ti + tj, (ti - tj).abs(), ti * tj]
            if cfg.use_route:
                parts.append(_route_mean(t, inp.dist, pi, pj, i0, i1))
                keys = _route_max_keys(t.detach(), inp.dist, inp.edge_index, rows)
                parts.append(torch.gather(t_pad, 0, _decode_keys(keys.index_select(0, (pi - i0) * n + pj), n)))
            if cfg.use_eta:
                parts.append(inp.eta[sl])
            y = net.topo_mlp(torch.cat(parts, dim=-1))
            out["u"] = y[:, 0]
            if cfg.use_rho:
                out["rho"] = torch.sigmoid(y[:, 1])
        if cfg.fused:
            g, u = out["g"], out["u"]
            if cfg.fusion == "pair":
                m = [g, u, (g - u).abs(), torch.sigmoid(g), torch.sigmoid(u)] + ([out["rho"]] if cfg.use_rho else [])
                omega = torch.sigmoid(net.gate_mlp(torch.stack(m, dim=-1)).squeeze(-1))
            else:
                omega = torch.sigmoid(net.gate_logit).expand_as(g)
            out["omega"], out["s"] = omega, g + omega * (u - g)
        else:
            out["s"] = out["g"] if cfg.geometry_stream else out["u"]
        for k, vals in acc.items():
            vals.append(out.get(k))
    return {k: (torch.cat(v) if v and v[0] is not None else None) for k, v in acc.items()}


def _loss(out):
    get = out.get if isinstance(out, dict) else lambda k: getattr(out, k)
    return sum(get(k).square().sum() for k in ("s", "g", "u", "a") if get(k) is not None)


@pytest.mark.parametrize("name", list(ABLATIONS))
@pytest.mark.parametrize("n,seed,small", [(2, 0, False), (5, 1, False), (19, 2, False), (40, 3, True)])
def test_fast_decode_matches_frozen_reference(name, n, seed, small):
    """Outputs and parameter gradients equal the materialised-z decode (float32 round-off)."""
    cfg = replace(ABLATIONS[name], node_attr_dim=8)
    if small:  # several blocks, several rows per route block
        cfg = replace(cfg, pair_chunk=150, route_rows_budget=400)
    f, _ = synthetic_model(n, seed=seed)
    net = _randomise(_model(cfg, seed=seed), scale=0.3, seed=seed)
    inp = ScorerInput.from_features(f)
    out = net(inp)
    ref = _reference_outputs(net, ScorerInput.from_features(f))
    for k, v in ref.items():
        got = getattr(out, k)
        assert (got is None) == (v is None), k
        if v is not None:
            torch.testing.assert_close(got, v, rtol=1e-5, atol=2e-5, msg=k)
    g_fast = torch.autograd.grad(_loss(out), list(net.parameters()), allow_unused=True)
    g_ref = torch.autograd.grad(_loss(ref), list(net.parameters()), allow_unused=True)
    for (pname, _), a, b in zip(net.named_parameters(), g_fast, g_ref):
        assert (a is None) == (b is None), pname
        if a is not None:
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-4 * (1 + float(b.abs().max())), msg=pname)
    # the second forward reads the cached per-input structures and is bit-identical
    with torch.no_grad():
        again = net(inp)
    assert torch.equal(again.s, out.s.detach())


def test_cached_input_still_rejects_modified_values():
    f, _ = synthetic_model(7, seed=0)
    inp = ScorerInput.from_features(f)
    net = _model()
    net(inp)
    assert inp.cache  # structures and the finiteness stamp are kept
    assert not replace(inp).cache  # replace starts a fresh cache
    inp.criteria[2, 0] = float("nan")  # in place: the version counter changes
    with pytest.raises(MidSurfError, match="criteria"):
        net(inp)


def test_state_dict_layout_is_unchanged():
    keys = {k: tuple(v.shape) for k, v in _model(ScorerConfig(node_attr_dim=22)).state_dict().items()}
    assert keys["topo_mlp.0.weight"] == (128, 484) and keys["topo_mlp.0.bias"] == (128,)
    assert len(keys) == 58 and sum(int(np.prod(s)) for s in keys.values()) == 220_807
