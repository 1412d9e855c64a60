"""The plain-torch ``FaceConv`` against the PyTorch Geometric layer it replaced.

The reference below is the PyG ``MessagePassing`` version of ``FaceConv`` as it was
before issue 35. Outputs are checked exactly (``torch.equal``, bit for bit), not to a
tolerance: both run the same torch kernels in the same order. Gradients are exact too,
except where PyG's fused aggregation shares one sum between two of sum / mean / var / std
(not in the shipped ``mean, max``): there they agree to float32 rounding. Layers on random graphs (isolated
faces, repeated edges, no edges) for every aggregation, their gradients, the random
initialisation under one seed, and every shipped checkpoint on the sample parts and two
real parts when ``../shared/realdata`` is there (face tokens on every part; all pair
outputs on the parts of at most 100 faces, as the decode reads only the tokens).
"""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import torch
from torch import nn

from midsurf_lib.scorer import MidSurfNet, ScorerConfig, as_input
from midsurf_lib.scorer.layers import AGGREGATIONS, FaceConv, _mlp, _reset_all, scatter_aggregate

pyg = pytest.importorskip("torch_geometric.nn")

REPO = Path(__file__).resolve().parents[2]
WEIGHTS = sorted((REPO / "midsurf_lib" / "weights").glob("*.pt"))
SAMPLES = REPO / "data" / "samples"
REALDATA = REPO.parent / "shared" / "realdata"
REAL_PARTS = ("openamr_motor_bracket", "openamr_side_panel")


class PygFaceConv(pyg.MessagePassing):
    """``FaceConv`` as PyG ``MessagePassing`` (the code before issue 35)."""

    def __init__(self, dim, edge_dim, aggr=("mean", "max"), act="silu"):
        super().__init__(aggr=list(aggr) if len(aggr) > 1 else aggr[0])
        self.dim = dim
        self.lin_msg = nn.Linear(dim + edge_dim, dim)
        self.update_mlp = _mlp(dim + dim * len(aggr), (dim,), dim, act)
        self.norm = nn.LayerNorm(dim)
        self.reset_parameters()

    def reset_parameters(self):
        super().reset_parameters()
        self.lin_msg.reset_parameters()
        _reset_all(self.update_mlp)
        self.norm.reset_parameters()

    def forward(self, x, edge_index, edge_attr):
        h = self.propagate(edge_index, x=x, edge_attr=edge_attr, size=(x.size(0), x.size(0)))
        return self.norm(x + self.update_mlp(torch.cat([x, h], dim=-1)))

    def message(self, x_j, edge_attr):
        return self.lin_msg(torch.cat([x_j, edge_attr], dim=-1))


def _graph(n, e, seed, edge_dim=4, dim=16):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, dim, generator=g)
    # faces n-2 and n-1 stay isolated; repeated edges allowed
    ei = torch.randint(0, max(n - 2, 1), (2, e), generator=g)
    ea = torch.randn(e, edge_dim, generator=g)
    return x, ei, ea


def _pair(aggr, seed=0, dim=16):
    torch.manual_seed(seed)
    new = FaceConv(dim, 4, aggr)
    ref = PygFaceConv(dim, 4, aggr)
    ref.load_state_dict(new.state_dict(), strict=True)
    return new, ref


AGGR_SETS = [("mean", "max"), ("mean",), ("max",), ("sum",), ("add", "min"), ("mean", "std"), ("var", "max", "sum")]


@pytest.mark.parametrize("aggr", AGGR_SETS, ids=["-".join(a) for a in AGGR_SETS])
@pytest.mark.parametrize("n,e", [(9, 30), (5, 0), (40, 200)])
def test_layer_equals_pyg_forward_and_backward(aggr, n, e):
    new, ref = _pair(aggr)
    assert new.state_dict().keys() == ref.state_dict().keys()
    x, ei, ea = _graph(n, e, seed=n + e)
    xa, xb = x.clone().requires_grad_(True), x.clone().requires_grad_(True)
    out_new, out_ref = new(xa, ei, ea), ref(xb, ei, ea)
    assert torch.equal(out_new, out_ref)
    w = torch.randn(out_new.shape, generator=torch.Generator().manual_seed(3))
    (out_new * w).sum().backward()
    (out_ref * w).sum().backward()
    # PyG's fused aggregation reuses one sum / mean for var and std: the same gradient,
    # summed in another order, so those pairs agree to float32 rounding, the rest exactly
    shared = len(set(aggr) & {"sum", "add", "mean", "var", "std"}) > 1
    same = (lambda a, b: torch.allclose(a, b, rtol=1e-5, atol=1e-6)) if shared else torch.equal
    assert same(xa.grad, xb.grad)
    for (name, p), (_, q) in zip(new.named_parameters(), ref.named_parameters()):
        assert same(p.grad, q.grad), name


def test_scatter_aggregate_by_hand():
    src = torch.tensor([[1.0, -2.0], [3.0, 4.0], [5.0, 0.5]])
    idx = torch.tensor([0, 0, 2])
    assert scatter_aggregate(src, idx, 4, "sum").tolist() == [[4.0, 2.0], [0.0, 0.0], [5.0, 0.5], [0.0, 0.0]]
    assert scatter_aggregate(src, idx, 4, "max").tolist() == [[3.0, 4.0], [0.0, 0.0], [5.0, 0.5], [0.0, 0.0]]
    assert scatter_aggregate(src, idx, 4, "min").tolist() == [[1.0, -2.0], [0.0, 0.0], [5.0, 0.5], [0.0, 0.0]]
    assert scatter_aggregate(src, idx, 4, "var").tolist() == [[1.0, 9.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
    assert scatter_aggregate(src, idx, 4, "std").tolist() == [[1.0, 3.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]


def test_unknown_aggregation_is_refused():
    from midsurf_lib.errors import MidSurfError

    with pytest.raises(MidSurfError, match="aggregations must be some of"):
        FaceConv(8, 4, ("mean", "median"))
    with pytest.raises(MidSurfError, match="gnn_aggr"):
        ScorerConfig(gnn_aggr=("lstm",))
    assert set(AGGREGATIONS) >= set(ScorerConfig().gnn_aggr)


def test_seeded_initialisation_is_unchanged(monkeypatch):
    """Training from a seed starts from the weights the PyG layers gave."""
    import midsurf_lib.scorer.model as model_mod

    cfg = ScorerConfig(node_attr_dim=8)
    torch.manual_seed(1003)
    new = MidSurfNet(cfg).state_dict()
    monkeypatch.setattr(model_mod, "FaceConv", PygFaceConv)
    torch.manual_seed(1003)
    ref = MidSurfNet(cfg).state_dict()
    assert new.keys() == ref.keys()
    assert all(torch.equal(new[k], ref[k]) for k in new)


def _with_pyg_layers(net: MidSurfNet) -> MidSurfNet:
    ref = copy.deepcopy(net)
    cfg = net.config
    for k, layer in enumerate(net.layers):
        conv = PygFaceConv(cfg.token_dim, cfg.edge_attr_dim, cfg.gnn_aggr, cfg.activation)
        conv.load_state_dict(layer.state_dict(), strict=True)
        ref.layers[k] = conv
    return ref.eval()


@pytest.fixture(scope="module")
def part_features():
    from midsurf_lib.brep import load_step
    from midsurf_lib.features import FeatureConfig, compute_features

    steps = sorted(SAMPLES.glob("*.step")) + [REALDATA / f"{n}.step" for n in REAL_PARTS if (REALDATA / f"{n}.step").is_file()]
    assert len(steps) >= 10, "the bundled samples are missing"
    return {p.stem: compute_features(load_step(p), FeatureConfig()) for p in steps}


def test_shipped_checkpoints_equal_pyg_on_parts(part_features):
    from midsurf_lib.checkpoint import load_checkpoint

    assert len(WEIGHTS) >= 2
    with_gnn = 0
    for path in WEIGHTS:
        net = load_checkpoint(path).model  # strict state-dict load into the plain-torch layers
        if not (net.config.topology_stream and net.config.topology_encoder == "gnn"):
            continue  # no FaceConv in this checkpoint: nothing PyG computed
        with_gnn += 1
        ref = _with_pyg_layers(net)
        with torch.no_grad():
            for name, feats in part_features.items():
                inp = as_input(feats)
                assert torch.equal(net.encode(inp), ref.encode(inp)), (path.name, name)
                if inp.n_faces > 100:
                    continue  # the decode reads only the tokens; the whole forward on the smaller parts
                a, b = net(feats), ref(feats)
                for field in ("s", "g", "u", "omega", "rho"):
                    x, y = getattr(a, field), getattr(b, field)
                    assert (x is None) == (y is None)
                    assert x is None or torch.equal(x, y), (path.name, name, field)
    assert with_gnn >= 2, "expected the shipped paper model and synth2 to use the GNN"
