"""Why does a scorer miss a wall? Per-stream logits and counterfactual probes.

For each canonical sanity part (``midsurf_lib.realbench.sanity``) and its reference
support relations, print the geometry logit ``g``, topology logit ``u``, gate weight
``omega`` and fused logit ``s`` of the shipped (or given) checkpoint, then three
counterfactuals on the topology stream's inputs, each changing one thing:

* ``eta=synth``  the four route-context features replaced by their median over the
  positive pairs of the bundled synthetic samples (``data/samples``);
* ``nodes=synth`` node attributes' graph-size statistics (degree fraction, mean
  distance, eccentricity, component fraction) replaced by the synthetic median;
* ``no-gate``     omega forced to 0 (geometry alone).

Usage::

    python benchmarks/diagnose_streams.py [--checkpoint PATH] [--parts plain_plate,tube]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import numpy as np
import torch

from midsurf_lib.brep import load_step
from midsurf_lib.checkpoint import load_checkpoint
from midsurf_lib.features import compute_features
from midsurf_lib.features.topology import NODE_ATTR_NAMES
from midsurf_lib.realbench.sanity import reference_groups, sanity_parts, write_sanity_step
from midsurf_lib.scorer import as_input

ROOT = Path(__file__).resolve().parents[1]
SIZE_STATS = [NODE_ATTR_NAMES.index(k) for k in ("degree_frac", "mean_dist", "eccentricity", "component_frac")]


def _synth_medians():
    from midsurf_lib.dataset import Dataset
    from midsurf_lib.metrics import pair_labels

    ds = Dataset(ROOT / "data" / "samples")
    etas, nodes = [], []
    for name in ds.names():
        s = ds.sample(name)
        model = s.load_model()
        f = compute_features(model)
        pos = pair_labels(s.relations, model.n_faces)  # bool [P] in the bundle's pair order
        etas.append(np.asarray(f.eta)[pos])
        nodes.append(np.asarray(f.node_attr))
    return np.median(np.concatenate(etas), 0), np.median(np.concatenate(nodes), 0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--parts", default=None, help="comma-separated sanity part names (default: all)")
    a = ap.parse_args(argv)
    path = a.checkpoint or ROOT / "midsurf_lib" / "weights" / "midsurfnet.pt"
    net = load_checkpoint(path).model.eval()
    eta_med, node_med = _synth_medians()
    want = set(a.parts.split(",")) if a.parts else None
    print(f"checkpoint {path}")
    print(f"{'part':20s} {'pair':>9s} {'g':>7s} {'u':>7s} {'omega':>6s} {'s':>7s} | {'u eta=synth':>11s} {'u nodes=synth':>13s} {'s no-gate':>9s}")
    with tempfile.TemporaryDirectory() as tmp:
        for part in sanity_parts():
            if want and part.name not in want:
                continue
            step = Path(tmp) / f"{part.name}.step"
            write_sanity_step(part, step)
            model = load_step(step)
            feats = compute_features(model)
            inp = as_input(feats)
            pairs = np.column_stack(np.triu_indices(model.n_faces, 1))
            index = {tuple(p): k for k, p in enumerate(map(tuple, pairs))}
            with torch.no_grad():
                out = net(inp)
                eta = inp.eta.clone()
                eta[:] = torch.as_tensor(eta_med, dtype=eta.dtype)
                out_eta = net(dataclasses.replace(inp, eta=eta))
                na = inp.node_attr.clone()
                na[:, SIZE_STATS] = torch.as_tensor(node_med[SIZE_STATS], dtype=na.dtype)
                out_nodes = net(dataclasses.replace(inp, node_attr=na))
            for ga, gb in reference_groups(part, model):
                for i in ga:
                    for j in gb:
                        k = index[(min(i, j), max(i, j))]
                        print(
                            f"{part.name:20s} {f'{i}-{j}':>9s} {float(out.g[k]):7.2f} {float(out.u[k]):7.2f} "
                            f"{float(out.omega[k]):6.3f} {float(out.s[k]):7.2f} | {float(out_eta.u[k]):11.2f} "
                            f"{float(out_nodes.u[k]):13.2f} {float(out.g[k]):9.2f}"
                        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
