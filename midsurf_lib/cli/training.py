"""``midsurf train``: train MidSurfNet on MidSurf-format datasets (resumable, fine-tuning with ``--init``).

The training loop is :func:`midsurf_lib.train.fit`; this module parses the arguments,
loads the feature mixture and ships the selected checkpoint.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
import sys
import time
from pathlib import Path

from midsurf_lib.errors import MidSurfError, positive_float, positive_int
from midsurf_lib.paths import DEFAULT_CACHE

__all__ = ["cmd_train", "register"]


def _ship(result, dest: Path, command: str) -> None:
    from midsurf_lib.checkpoint import save_checkpoint

    names = tuple(f"attr{k}" for k in range(result.model.config.node_attr_dim))
    extra = {"epochs_completed": len(result.history)}
    src = result.out_dir / "best.json" if result.out_dir else None
    if src and src.exists():
        run = json.loads(src.read_text())
        names = tuple(run["node_attr_names"])
        # the run's best epoch and training settings (lr, seed, epochs) travel with the weights
        extra.update({k: run[k] for k in ("epoch", "train_config") if k in run})
    save_checkpoint(dest, result.model, result.theta, names, metrics=result.best, command=command, extra=extra)


def _init_state(path, scfg):
    """Weights of a checkpoint to fine-tune from (``--init``), checked against the config."""
    if not path:
        return None
    from midsurf_lib.checkpoint import load_checkpoint
    from midsurf_lib.scorer import MidSurfNet, widen_state

    ck = load_checkpoint(path)
    if ck.config.to_dict() == scfg.to_dict():
        return ck.model.state_dict()
    variants = {k: getattr(scfg, k) for k in ("use_aspect", "use_hops", "use_patch", "use_gauge", "use_labeller")}
    if any(getattr(ck.config, k) for k in variants) or dataclasses.replace(ck.config, **variants).to_dict() != scfg.to_dict():
        raise MidSurfError(f"{path}: --init checkpoint has another scorer config than this run")
    # --aspect / --hops / --patch / --gauge / --labeller from a checkpoint without them: the new input columns start at zero
    return widen_state(ck.model.state_dict(), MidSurfNet(scfg))


def cmd_train(args) -> int:
    from midsurf_lib.io import check_output_dir, check_output_file
    from midsurf_lib.scorer import ABLATIONS, ScorerConfig
    from midsurf_lib.train import TOPOLOGY_PARAMS, TrainConfig, fit
    from midsurf_lib.training_data import load_mixture

    check_output_dir(args.out)
    if args.ship:
        check_output_file(args.ship)
    t0 = time.perf_counter()
    splits = {}
    for split in ("train", "val"):
        items, skipped = load_mixture(args.data, split, args.cache, skip_errors=args.skip_broken)
        for name, why in skipped:
            print(f"skipped {split} model {name}: {why}", file=sys.stderr)
        splits[split] = items
    train, val = splits["train"], splits["val"]
    print(f"features ready: {len(train)} train / {len(val)} val models ({time.perf_counter() - t0:.1f} s)")
    n_attr = int(train[0][0].node_attr.shape[1])
    if args.ablation:
        if args.ablation not in ABLATIONS:
            raise MidSurfError(f"unknown ablation {args.ablation!r}; choose from {sorted(ABLATIONS)}")
        scfg = dataclasses.replace(ABLATIONS[args.ablation], node_attr_dim=n_attr)
    else:
        scfg = ScorerConfig(node_attr_dim=n_attr)
    scfg = dataclasses.replace(scfg, use_aspect=args.aspect, use_hops=args.hops, use_patch=args.patch,
                               use_gauge=args.gauge, use_labeller=args.labeller, crit_bins=args.bins)  # fmt: skip
    if args.no_shape:
        scfg = dataclasses.replace(scfg, use_shape=False)
    if args.crit_hidden:
        scfg = dataclasses.replace(scfg, crit_hidden=tuple(args.crit_hidden))
    freeze = TOPOLOGY_PARAMS if args.freeze_topology else ()
    cfg = TrainConfig(epochs=args.epochs, num_threads=args.threads, freeze=freeze, **({"lr": args.lr} if args.lr else {}),
                      **({"seed": args.seed} if args.seed is not None else {}))  # fmt: skip
    command = "midsurf train " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    res = fit(train, val, scfg, cfg, out_dir=args.out, resume=not args.restart, max_epochs=args.max_epochs,
              command=command, init_state=_init_state(args.init, scfg))  # fmt: skip
    print(f"trained {res.epochs_run} epoch(s) in this call; best epoch {res.best.get('epoch')}: "
          f"val AP {res.best.get('ap', float('nan')):.4f}, F1 {res.best.get('f1', float('nan')):.4f}, theta {res.theta:.4f}")  # fmt: skip
    if args.ship:
        _ship(res, Path(args.ship), command)
        print(f"shipped checkpoint -> {args.ship}")
    return 0


def register(sub) -> None:
    """Add ``train`` to the top-level subparsers."""
    p = sub.add_parser("train", help="train MidSurfNet on a MidSurf-format dataset (resumable)")
    p.add_argument("--data", required=True, nargs="+", metavar="DIR[:limit=N][:repeat=K]",
                   help="one or more MidSurf folders; ':limit=N' keeps the first N models of each split, ':val=0' leaves the folder out of validation, "
                   "':repeat=K' lists each training model K times per epoch")  # fmt: skip
    p.add_argument("--init", default=None, help="start from this checkpoint's weights (fine-tuning)")
    p.add_argument("--out", required=True, help="run folder (resume.pt, log.csv, best.pt)")
    p.add_argument("--cache", default=DEFAULT_CACHE)
    p.add_argument("--epochs", type=positive_int, default=100)
    p.add_argument("--max-epochs", type=positive_int, default=None, help="stop after this many epochs in this call")
    p.add_argument("--ablation", default=None, help="train an ablation variant (see scorer.ABLATIONS)")
    p.add_argument("--aspect", action="store_true",
                   help="also feed pair distance over face width to the geometry stream and the gate "
                   "(ScorerConfig.use_aspect; not in the paper); with --init from a checkpoint without it, "
                   "the new inputs start at zero")  # fmt: skip
    p.add_argument("--hops", action="store_true",
                   help="also feed the pair's hop distance D_ij/N to the geometry stream and the gate "
                   "(ScorerConfig.use_hops; not in the paper)")  # fmt: skip
    p.add_argument("--patch", action="store_true",
                   help="also feed pair distance over the faces' smooth-patch widths to the geometry stream and the gate "
                   "(ScorerConfig.use_patch; not in the paper; needs feature version 3)")  # fmt: skip
    p.add_argument("--gauge", action="store_true",
                   help="also feed the pair's opposing-ray coverage and ray gauge (median ray length through the material, "
                   "over the part size and the face and patch widths) to the geometry stream and the gate "
                   "(ScorerConfig.use_gauge; not in the paper; needs feature version 4)")  # fmt: skip
    p.add_argument("--labeller", action="store_true",
                   help="also feed the wall labeller's reading of the pair (its decision, coverages, thinness and backing tests) "
                   "to the geometry stream and the gate (ScorerConfig.use_labeller; not in the paper; needs feature version 5)")  # fmt: skip
    p.add_argument("--bins", type=int, default=0, metavar="T",
                   help="encode the criterion MLP's inputs piecewise-linearly over T quantile bins of the training pairs "
                   "(ScorerConfig.crit_bins; not in the paper; default 0: raw inputs)")  # fmt: skip
    p.add_argument("--no-shape", action="store_true",
                   help="drop the geometry stream's shape head (ScorerConfig.use_shape=False, as the 'W/O Shape' ablation)")  # fmt: skip
    p.add_argument("--crit-hidden", type=positive_int, nargs="+", default=None, metavar="WIDTH",
                   help="hidden layer widths of the criterion MLP (ScorerConfig.crit_hidden; default 64 64, the paper's)")  # fmt: skip
    p.add_argument("--freeze-topology", action="store_true",
                   help="keep the topology stream's weights fixed (fine-tune the geometry stream and the gate)")  # fmt: skip
    p.add_argument("--lr", type=positive_float, default=None, help="peak learning rate (default TrainConfig.lr, 3e-4)")
    p.add_argument("--seed", type=int, default=None, help="seed of the initialisation and model order (default TrainConfig.seed, 1003)")
    p.add_argument("--threads", type=positive_int, default=None)
    p.add_argument("--ship", default=None, help="also write the selected checkpoint here")
    p.add_argument("--skip-broken", action="store_true", help="leave out (and list) models that fail to load")
    p.add_argument("--restart", action="store_true", help="ignore the resume state in --out and train from epoch 0")
    p.set_defaults(func=cmd_train)
