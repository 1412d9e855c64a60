"""Shipped MidSurfNet checkpoints: safe to load, self-describing, written atomically.

A checkpoint is one ``.pt`` file holding only tensors and plain containers, so it loads
with ``torch.load(path, weights_only=True)``::

    {"format": "midsurfnet-checkpoint", "version": 1,
     "state_dict": {name: tensor, ...},
     "meta": "<JSON text>"}

The JSON text (also written next to it as ``NAME.json`` for people to read) holds the
:class:`~midsurf_lib.scorer.ScorerConfig`, the operating threshold ``theta``, the node
attribute names and their number, the validation metrics, the training command and any extra fields.
:func:`load_checkpoint` reads only the ``.pt`` file, always with ``weights_only=True``
(never unpickling arbitrary objects), and reports anything that is not such a file as a
:class:`~midsurf_lib.errors.MidSurfError`.
"""

from __future__ import annotations

import io
import json
import pickle
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import torch

from midsurf_lib.errors import MidSurfError, check_probability
from midsurf_lib.io import dumps_json, jsonable, write_bytes, write_text
from midsurf_lib.scorer import MidSurfNet, ScorerConfig

__all__ = ["FORMAT", "VERSION", "Checkpoint", "load_checkpoint", "save_checkpoint"]

FORMAT = "midsurfnet-checkpoint"
VERSION = 1


@dataclass
class Checkpoint:
    """A loaded checkpoint: the model (eval mode) and its metadata."""

    model: MidSurfNet
    config: ScorerConfig
    theta: float
    node_attr_names: tuple
    metrics: dict = field(default_factory=dict)
    command: str = ""
    meta: dict = field(default_factory=dict)


def save_checkpoint(
    path,
    model: MidSurfNet,
    theta: float,
    node_attr_names,
    metrics: dict | None = None,
    command: str = "",
    extra: dict | None = None,
) -> Path:
    """Write ``path`` (``.pt``) and its readable twin ``path.with_suffix('.json')``.

    Parameters
    ----------
    path : str or Path
    model : MidSurfNet
    theta : float
        Validation-selected operating threshold.
    node_attr_names : sequence of str
        Column names of ``PairFeatures.node_attr`` the model was trained on (their
        number must equal ``model.config.node_attr_dim``).
    metrics : dict, optional
        Validation metrics (non-finite floats are stored as null).
    command : str
        The training command line.
    extra : dict, optional
        Further JSON fields (epoch, feature config key, ...).
    """
    path = Path(path)
    theta = check_probability(theta)
    names = tuple(str(n) for n in node_attr_names)
    if model.config.topology_stream and len(names) != model.config.node_attr_dim:
        raise MidSurfError(f"{path}: {len(names)} node attribute names for node_attr_dim={model.config.node_attr_dim}")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "scorer_config": model.config.to_dict(),
        "theta": float(theta),
        "node_attr_names": list(names),
        "node_attr_dim": int(model.config.node_attr_dim),
        "metrics": jsonable(metrics or {}),
        "command": str(command),
        **jsonable(extra or {}),
    }
    text = dumps_json(meta, indent=1, sort_keys=True)
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    buf = io.BytesIO()
    torch.save({"format": FORMAT, "version": VERSION, "state_dict": state, "meta": text}, buf)
    write_bytes(path, buf.getvalue())
    write_text(path.with_suffix(".json"), text + "\n")
    return path


def _load_failure(exc: Exception) -> str:
    """The reason in a ``torch.load`` error, without torch's advice to load unsafely."""
    text = str(exc).strip()
    if not text:
        return type(exc).__name__
    m = re.search(r"WeightsUnpickler error:\s*(.+?)\s*(?:Check the documentation|$)", text, re.S)
    if m:
        return " ".join(m.group(1).split())
    first = text.splitlines()[0].split(". ")[0].rstrip(".")  # torch appends advice sentences
    return "the weights-only loader refused it" if "weights_only" in first else first


def load_checkpoint(path) -> Checkpoint:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Raises
    ------
    MidSurfError
        The file is missing, is not a torch file, holds objects that ``weights_only``
        refuses, lacks a key, has an unknown format/version, bad metadata JSON, an
        invalid scorer config, or weights that do not fit that config.
    """
    path = Path(path)
    if not path.is_file():
        raise MidSurfError(f"{path}: checkpoint file not found")
    try:
        with warnings.catch_warnings():  # torch warns about foreign pickle protocols before refusing them
            warnings.simplefilter("ignore")
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, OSError, AttributeError, TypeError) as exc:
        msg = _load_failure(exc)
        raise MidSurfError(f"{path}: not a MidSurfNet checkpoint (cannot be loaded safely: {msg})") from None
    except Exception as exc:  # noqa: BLE001 - any other unpickling failure is still a bad file
        raise MidSurfError(f"{path}: not a MidSurfNet checkpoint ({type(exc).__name__})") from None
    if not isinstance(obj, dict):
        raise MidSurfError(f"{path}: not a MidSurfNet checkpoint (top level is {type(obj).__name__}, not a dict)")
    for key in ("format", "version", "state_dict", "meta"):
        if key not in obj:
            raise MidSurfError(f"{path}: not a MidSurfNet checkpoint (missing key '{key}')")
    if obj["format"] != FORMAT:
        raise MidSurfError(f"{path}: format {obj['format']!r} is not {FORMAT!r}")
    if obj["version"] != VERSION:
        raise MidSurfError(f"{path}: checkpoint version {obj['version']!r} is not supported (expected {VERSION})")
    if not isinstance(obj["meta"], str):
        raise MidSurfError(f"{path}: checkpoint metadata is not JSON text")
    try:
        meta = json.loads(obj["meta"])
    except json.JSONDecodeError as exc:
        raise MidSurfError(f"{path}: checkpoint metadata is not valid JSON ({exc})") from None
    for key in ("scorer_config", "theta", "node_attr_names"):
        if key not in meta:
            raise MidSurfError(f"{path}: checkpoint metadata lacks '{key}'")
    if not isinstance(meta["scorer_config"], dict):
        raise MidSurfError(f"{path}: 'scorer_config' is not an object")
    try:
        config = ScorerConfig.from_dict(meta["scorer_config"])
        theta = check_probability(meta["theta"], "stored theta")
    except (MidSurfError, TypeError, ValueError) as exc:
        raise MidSurfError(f"{path}: {exc}") from None
    names = meta["node_attr_names"]
    if not isinstance(names, list) or (config.topology_stream and len(names) != config.node_attr_dim):
        raise MidSurfError(f"{path}: node_attr_names do not match node_attr_dim={config.node_attr_dim}")
    state = obj["state_dict"]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise MidSurfError(f"{path}: 'state_dict' is not a mapping of tensors")
    model = MidSurfNet(config)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[0]
        raise MidSurfError(f"{path}: weights do not match the stored scorer config ({first})") from None
    model.eval()
    return Checkpoint(
        model=model,
        config=config,
        theta=theta,
        node_attr_names=tuple(meta["node_attr_names"]),
        metrics=meta.get("metrics", {}) or {},
        command=meta.get("command", ""),
        meta=meta,
    )
