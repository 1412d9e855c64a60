"""Matplotlib figure functions: one per figure of the kit.

Each takes arrays or dicts (never a model object, never a file it has to find) and
returns a :class:`matplotlib.figure.Figure`; :func:`save_figure` writes one atomically.
The notebooks and ``make figures`` call the same functions, so both show the same
pictures. Figures are made with :class:`matplotlib.figure.Figure` directly (no pyplot
state), which works under any backend and never opens a window.

>>> import numpy as np
>>> fig = score_heatmap(np.eye(3))
>>> len(fig.axes) >= 1
True
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from midsurf_lib.decision import retained

__all__ = [
    "completion_by_kind",
    "criteria_scatter",
    "figure_png",
    "grouping_panel",
    "learning_curves",
    "metrics_by_density_bins",
    "metrics_by_face_bins",
    "read_log_csv",
    "save_figure",
    "score_heatmap",
    "support_graph",
    "thickness_histogram",
    "threshold_sweep",
]

#: Face-count bins of the breakdowns (DESIGN.md): [3,21) [21,50) [50,100) [100,150) [150,200) [200,250].
FACE_BINS = (3, 21, 50, 100, 150, 200, 251)


def _floats(values) -> np.ndarray:
    """Float array with ``None`` (an empty bin) as NaN."""
    return np.array([np.nan if v is None else float(v) for v in np.asarray(values, dtype=object).reshape(-1)])


def _fig(w: float = 5.0, h: float = 3.6, **kw) -> Figure:
    return Figure(figsize=(w, h), layout="constrained", **kw)


def save_figure(fig: Figure, path: str | os.PathLike, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix: png, svg, pdf) atomically."""
    from midsurf_lib.io import write_with

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    return write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=dpi))


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """PNG bytes of a figure (for ``ipywidgets.Image`` and ``IPython.display.Image``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


# ------------------------------------------------------------------------- pair level


def score_heatmap(
    P: np.ndarray,
    *,
    labels: np.ndarray | None = None,
    order: Sequence[int] | None = None,
    theta: float | None = None,
    title: str = "pair scores",
) -> Figure:
    """Score matrix ``P [N, N]`` as an image; labelled relations ringed, retained pairs dotted.

    Parameters
    ----------
    P : float array [N, N]
        Symmetric scores in [0, 1].
    labels : int array [R, 2], optional
        Reference support relations (drawn as open squares).
    order : sequence of int, optional
        Face order for rows/columns (e.g. by group), default 0..N-1.
    theta : float, optional
        Pairs with ``p >= theta`` get a small dot.
    """
    P = np.asarray(P, dtype=float)
    n = P.shape[0]
    order = np.arange(n) if order is None else np.asarray(order)
    inv = np.empty(n, dtype=int)
    inv[order] = np.arange(n)
    fig = _fig(5.2, 4.4)
    ax = fig.add_subplot()
    im = ax.imshow(P[np.ix_(order, order)], cmap="viridis", vmin=0, vmax=1, interpolation="nearest")
    fig.colorbar(im, ax=ax, label="$p_{ij}$", shrink=0.85)
    if labels is not None and len(labels):
        lab = np.asarray(labels).reshape(-1, 2)
        a, b = inv[lab[:, 0]], inv[lab[:, 1]]
        ax.scatter(np.r_[a, b], np.r_[b, a], s=36, facecolors="none", edgecolors="red", lw=1.0, label="label")
    if theta is not None:
        i, j = np.nonzero(retained(P[np.ix_(order, order)], theta))
        keep = i != j
        ax.scatter(j[keep], i[keep], s=4, c="white", label=f"p >= {theta:.2f}")
    if labels is not None or theta is not None:
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_xlabel("face j")
    ax.set_ylabel("face i")
    ax.set_title(title)
    return fig


def threshold_sweep(
    thetas: np.ndarray,
    precision: np.ndarray,
    recall: np.ndarray,
    f1: np.ndarray | None = None,
    *,
    selected: float | None = None,
    xlabel: str = r"threshold $\theta$",
    title: str = "threshold sweep",
) -> Figure:
    """Precision, recall and F1 against a threshold; ``selected`` marks the operating point."""
    thetas, precision, recall = (np.asarray(a, dtype=float) for a in (thetas, precision, recall))
    if f1 is None:
        with np.errstate(invalid="ignore", divide="ignore"):
            f1 = np.where(precision + recall > 0, 2 * precision * recall / (precision + recall), 0.0)
    fig = _fig()
    ax = fig.add_subplot()
    ax.plot(thetas, precision, label="precision")
    ax.plot(thetas, recall, label="recall")
    ax.plot(thetas, f1, label="F1", lw=2)
    if selected is not None:
        ax.axvline(selected, color="k", ls="--", lw=1, label=f"selected {selected:.3g}")
    ax.set_xlim(float(np.min(thetas)), float(np.max(thetas)))
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("score")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def criteria_scatter(
    x: np.ndarray,
    y: np.ndarray,
    positive: np.ndarray,
    *,
    xlabel: str = "d / L",
    ylabel: str = "normal cosine",
    x_threshold: float | None = None,
    y_threshold: float | None = None,
    title: str = "criteria of all pairs",
) -> Figure:
    """Two criteria of every pair, labelled pairs highlighted, optional fixed thresholds as lines.

    Pairs inside the accept box (``x <= x_threshold`` and ``y <= y_threshold``) are what a
    fixed-threshold rule keeps; positives outside the box are its misses.
    """
    x, y, pos = np.asarray(x, float), np.asarray(y, float), np.asarray(positive, bool)
    fig = _fig()
    ax = fig.add_subplot()
    ax.scatter(x[~pos], y[~pos], s=5, c="0.6", alpha=0.5, label="other pairs")
    ax.scatter(x[pos], y[pos], s=16, c="tab:red", label="support relations")
    if x_threshold is not None:
        ax.axvline(x_threshold, color="k", ls="--", lw=1)
    if y_threshold is not None:
        ax.axhline(y_threshold, color="k", ls=":", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    return fig


# ------------------------------------------------------------------------- breakdowns


def completion_by_kind(rates: Mapping[str, Mapping[str, float]] | Mapping[str, float], *, title: str = "completion rate") -> Figure:
    """Completion rate per kind (constant / variable / multi-wall / overall) as grouped bars.

    ``rates`` is ``{method: {kind: rate}}`` or, for one method, ``{kind: rate}``; rates in [0, 1].
    """
    if rates and not isinstance(next(iter(rates.values())), Mapping):
        rates = {"": rates}
    methods = list(rates)
    kinds = list(dict.fromkeys(k for m in methods for k in rates[m]))
    width = 0.8 / max(len(methods), 1)
    fig = _fig(max(4.0, 1.2 * len(kinds) + 1.5), 3.6)
    ax = fig.add_subplot()
    x = np.arange(len(kinds))
    for m_i, m in enumerate(methods):
        vals = [100.0 * (np.nan if rates[m].get(k) is None else float(rates[m][k])) for k in kinds]
        bars = ax.bar(x + (m_i - (len(methods) - 1) / 2) * width, vals, width, label=m or None)
        ax.bar_label(bars, fmt="%.0f", fontsize=7)
    ax.set_xticks(x, kinds)
    ax.set_ylim(0, 105)
    ax.set_ylabel("completed models [%]")
    ax.set_title(title)
    if len(methods) > 1 or methods[0]:
        ax.legend(fontsize=8)
    return fig


def _bin_labels(edges: Sequence[float]) -> list[str]:
    return [f"[{edges[i]:g},{edges[i + 1]:g})" for i in range(len(edges) - 1)]


def metrics_by_face_bins(
    bins: Sequence[str] | Sequence[float],
    f1: Mapping[str, Sequence[float]] | Sequence[float],
    fp_gt: Mapping[str, Sequence[float]] | Sequence[float],
    *,
    counts: Sequence[int] | None = None,
    title: str = "by face count",
) -> Figure:
    """F1 (bars, left) and false-positive / ground-truth ratio (lines, right) per face-count bin.

    ``bins`` are labels or bin edges (``len(f1) + 1`` numbers); ``f1`` and ``fp_gt`` are
    sequences (one method) or ``{method: sequence}``; ``counts`` models per bin.
    """
    return _two_metric_bins(bins, f1, fp_gt, "F1", "FP / GT", counts, title, "faces per model")


def metrics_by_density_bins(
    bins: Sequence[str] | Sequence[float],
    metrics: Mapping[str, Sequence[float]],
    *,
    counts: Sequence[int] | None = None,
    title: str = "by pair density",
) -> Figure:
    """Several metrics (e.g. precision, recall, F1) per pair-density bin ``100|E*|/C(N,2)``."""
    labels = _labels_of(bins, len(next(iter(metrics.values()))))
    fig = _fig(5.4, 3.6)
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    for name, vals in metrics.items():
        ax.plot(x, _floats(vals), marker="o", label=name)
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("pair density [%]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _annotate_counts(ax, x, counts)
    return fig


def _labels_of(bins, n: int) -> list[str]:
    bins = list(bins)
    if len(bins) == n + 1 and all(isinstance(b, (int, float, np.integer, np.floating)) for b in bins):
        return _bin_labels(bins)
    return [str(b) for b in bins]


def _annotate_counts(ax, x, counts) -> None:
    if counts is None:
        return
    for xi, c in zip(x, counts):
        ax.annotate(f"n={c}", (xi, 0.0), xytext=(0, 2), textcoords="offset points", ha="center", fontsize=7, color="0.3")


def _two_metric_bins(bins, left, right, lname, rname, counts, title, xlabel) -> Figure:
    if not isinstance(left, Mapping):
        left, right = {"": left}, {"": right}
    methods = list(left)
    labels = _labels_of(bins, len(next(iter(left.values()))))
    x = np.arange(len(labels))
    width = 0.8 / max(len(methods), 1)
    fig = _fig(6.0, 3.8)
    ax = fig.add_subplot()
    ax2 = ax.twinx()
    for m_i, m in enumerate(methods):
        off = (m_i - (len(methods) - 1) / 2) * width
        ax.bar(x + off, np.nan_to_num(_floats(left[m])), width, alpha=0.8, label=f"{m} {lname}".strip())
        ax2.plot(x, _floats(right[m]), marker="s", ls="--", label=f"{m} {rname}".strip())
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(lname)
    ax2.set_ylabel(rname)
    ax2.set_ylim(bottom=0)
    ax.set_xlabel(xlabel)
    ax.set_title(title)
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    _annotate_counts(ax, x, counts)
    return fig


# ------------------------------------------------------------------------- geometry / data


def thickness_histogram(
    distances: np.ndarray,
    *,
    weights: np.ndarray | None = None,
    nominal: Sequence[float] = (),
    bins: int | np.ndarray = 60,
    xlabel: str = "distance between paired faces [mm]",
    title: str = "wall thickness",
) -> Figure:
    """Histogram of pair distances (e.g. of labelled pairs): one peak per wall thickness.

    ``nominal`` thicknesses (from the metadata) are drawn as vertical lines, so a
    multi-thickness part shows several peaks that no single distance threshold separates
    from the lateral-face distances.
    """
    d = np.asarray(distances, dtype=float).reshape(-1)
    fig = _fig()
    ax = fig.add_subplot()
    ax.hist(d, bins=bins, weights=weights, color="tab:blue", alpha=0.8)
    for t in nominal:
        ax.axvline(float(t), color="tab:red", ls="--", lw=1)
    if len(nominal):
        ax.plot([], [], color="tab:red", ls="--", lw=1, label="nominal thickness")
        ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("pairs" if weights is None else "weight")
    ax.set_title(title)
    return fig


def read_log_csv(path_or_text: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a training log CSV (header row, numeric columns) into ``{column: array}``.

    Accepts a path or the CSV text itself; empty cells become NaN.
    """
    text = str(path_or_text)
    if "\n" not in text and Path(text).exists():
        text = Path(text).read_text()
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return {}
    head, body = rows[0], [r for r in rows[1:] if r]
    out = {}
    for c, name in enumerate(head):
        vals = []
        for r in body:
            try:
                vals.append(float(r[c]) if c < len(r) and r[c] != "" else np.nan)
            except ValueError:
                vals.append(np.nan)
        out[name.strip()] = np.asarray(vals)
    return out


def learning_curves(
    log: Mapping[str, np.ndarray] | str | os.PathLike,
    *,
    x: str = "epoch",
    loss: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
    title: str = "learning curves",
) -> Figure:
    """Loss columns (left panel, log scale) and validation metrics (right panel) against ``x``.

    ``log`` is ``{column: array}`` or a CSV path/text (:func:`read_log_csv`), e.g. the
    ``log.csv`` of :func:`midsurf_lib.train.fit`. By default, columns containing ``loss``
    go left and the ``val_*`` columns go right (all other numeric columns when there is
    none, except ``lr``, ``theta`` and times); a column ``is_best`` marks the epoch of the
    selected checkpoint with a dashed line.
    """
    if not isinstance(log, Mapping):
        log = read_log_csv(log)
    cols = [c for c in log if c != x]
    loss = list(loss) if loss is not None else [c for c in cols if "loss" in c]
    skip = {"lr", "time", "time_s", "seconds", "step", "theta", "is_best"}
    if metrics is None:
        metrics = [c for c in cols if c.startswith("val_")] or [c for c in cols if c not in loss and c not in skip]
    metrics = list(metrics)
    xs = np.asarray(log[x], float) if x in log else np.arange(len(next(iter(log.values()))))
    fig = _fig(8.0, 3.4)
    a1, a2 = fig.subplots(1, 2)
    for c in loss:
        a1.plot(xs, log[c], label=c)
    if loss and np.nanmin(np.concatenate([np.asarray(log[c], float) for c in loss])) > 0:
        a1.set_yscale("log")
    a1.set_xlabel(x)
    a1.set_title("loss")
    for c in metrics:
        a2.plot(xs, log[c], label=c)
    a2.set_xlabel(x)
    a2.set_ylim(0, 1.02)
    a2.set_title("validation")
    if "is_best" in log and np.nansum(log["is_best"]) > 0:
        best = xs[np.flatnonzero(np.asarray(log["is_best"]) > 0)[-1]]
        for a in (a1, a2):
            a.axvline(best, color="k", ls="--", lw=0.8)
        a2.plot([], [], color="k", ls="--", lw=0.8, label=f"selected ({x} {best:g})")
    for a in (a1, a2):
        if a.lines:
            a.legend(fontsize=7)
        a.grid(alpha=0.3)
    fig.suptitle(title)
    return fig


def grouping_panel(
    images: Mapping[str, np.ndarray] | Sequence[np.ndarray],
    *,
    titles: Sequence[str] | None = None,
    ncols: int | None = None,
    title: str = "grouping stability",
) -> Figure:
    """Several groupings of one model side by side (images from :func:`~midsurf_lib.viz.scene.render_image`).

    ``images`` is ``{caption: uint8 [H, W, 3]}`` or a list with ``titles``; use it to show
    a rule-based grouping under several seeds / thresholds next to the learned one.
    """
    if isinstance(images, Mapping):
        titles, images = list(images.keys()), list(images.values())
    images = list(images)
    titles = list(titles) if titles is not None else [""] * len(images)
    n = len(images)
    ncols = ncols or min(n, 4)
    nrows = int(np.ceil(n / ncols))
    fig = _fig(3.0 * ncols, 2.6 * nrows + 0.4)
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).reshape(-1)
    for ax, img, t in zip(axes, images, titles):
        ax.imshow(img)
        ax.set_title(t, fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.suptitle(title)
    return fig


# ------------------------------------------------------------------------- composition


def support_graph(
    edges,
    composition=None,
    n_faces: int | None = None,
    *,
    show_lateral: bool = True,
    title: str = "support graph",
) -> Figure:
    """The support graph drawn by its composition (Algorithm 1).

    Each group ``(A_k, B_k)`` is a column pair (side A left, light shade; side B right,
    dark shade); each non-bipartite component is a red ring with its edges; lateral
    faces (when ``n_faces`` is given) sit in a grey row at the bottom. Node labels are
    face ids.
    """
    from midsurf_lib.compose import compose
    from midsurf_lib.viz.scene import face_colors

    edges = np.asarray(list(edges) if not isinstance(edges, np.ndarray) else edges, dtype=int).reshape(-1, 2)
    comp = composition if composition is not None else compose(edges)
    n = n_faces if n_faces is not None else (int(edges.max()) + 1 if len(edges) else 0)
    rgb = face_colors(comp, max(n, 1))
    pos: dict[int, tuple[float, float]] = {}
    x = 0.0
    for a, b in comp.groups:
        for col, side in enumerate((a, b)):
            for r, f in enumerate(side):
                pos[f] = (x + 1.2 * col, -float(r))
        x += 2.6
    for c in comp.non_bipartite:
        ang = np.linspace(0, 2 * np.pi, len(c), endpoint=False) + np.pi / 2
        rad = 0.35 * len(c) ** 0.5 + 0.4
        for f, t in zip(c, ang):
            pos[f] = (x + rad + rad * np.cos(t), -rad + rad * np.sin(t))
        x += 2 * rad + 1.2
    lateral = [f for f in range(n) if f not in pos] if show_lateral else []
    depth = min((p[1] for p in pos.values()), default=0.0)
    for k, f in enumerate(lateral):
        pos[f] = (0.9 * k, depth - 1.6)
    width = max(x, 0.9 * len(lateral), 2.0)
    fig = _fig(min(1.5 + 0.6 * width, 10.0), min(1.5 + 0.6 * (2.6 - depth), 6.0))
    ax = fig.add_subplot()
    for i, j in edges:
        if i in pos and j in pos:
            (x0, y0), (x1, y1) = pos[int(i)], pos[int(j)]
            ax.plot([x0, x1], [y0, y1], color="0.35", lw=1.2, zorder=1)
    for f, (px, py) in pos.items():
        ax.scatter([px], [py], s=300, color=rgb[f] if f < len(rgb) else "0.7", edgecolors="k", linewidths=0.6, zorder=2)
        c = rgb[f] if f < len(rgb) else (0.7, 0.7, 0.7)
        light = 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2] > 0.5
        ax.annotate(str(f), (px, py), ha="center", va="center", fontsize=8, zorder=3, color="k" if light else "w")
    ax.set_title(title + f" ({len(comp.groups)} groups, {len(comp.non_bipartite)} non-bipartite)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.15)
    ax.axis("off")
    return fig
