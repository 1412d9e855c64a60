"""The face-pair viewer: ipywidgets controls bound to a :class:`PairViewerState`.

The viewer shows a :class:`~midsurf_lib.viz.scene.PairScene` through the backend that
:mod:`midsurf_lib.viz.backend` chose: an interactive trame view in JupyterLab, or a
PNG re-rendered off-screen after every change (the static fallback). All logic lives
in the state; the callbacks here only forward widget events to it and redraw.

Controls
--------
* ``theta`` slider: re-thresholds ``P`` and recomposes live (Algorithm 1);
* ``face`` box (or a click on the 3D view with the trame backend): selects a face and
  lists its partners with their scores; partners are outlined cyan, the face yellow;
* layer check boxes: solid (group colours), score heatmap, mid-surface;
* annotation mode: compose the annotation set instead of the scores, toggle the
  relation (selected face, ``pair with``), start from the current edges, save the set
  as a MidSurf ``.txt`` file (atomic).

>>> import numpy as np
>>> from midsurf_lib.viz.widgets import partner_table_html
>>> from midsurf_lib.viz.state import Partner
>>> "0.900" in partner_table_html(3, [Partner(1, 0.9, True, False)])
True
"""

from __future__ import annotations

import html
import os
from typing import Any

import numpy as np

from midsurf_lib.viz import backend as _backend
from midsurf_lib.viz.scene import PairScene
from midsurf_lib.viz.state import PairViewerState

__all__ = [
    "PairViewer",
    "fixed_threshold_rule",
    "pair_viewer",
    "partner_table_html",
    "rule_report",
    "summary_html",
    "threshold_explorer",
]


def partner_table_html(face: int | None, partners, limit: int = 12) -> str:
    """An HTML table of a face's partners (score, retained, annotated)."""
    if face is None:
        return "<i>select a face to see its partners</i>"
    rows = "".join(
        f"<tr><td>{p.face}</td><td>{p.score:.3f}</td><td>{'yes' if p.retained else ''}</td>"
        f"<td>{'yes' if p.annotated else ''}</td></tr>"
        for p in partners[:limit]
    )
    more = f"<tr><td colspan=4>... {len(partners) - limit} more</td></tr>" if len(partners) > limit else ""
    return (
        f"<b>face {face}</b>: {len(partners)} candidate partner(s)"
        "<table class='midsurf-partners'><tr><th>face</th><th>score</th><th>retained</th><th>labelled</th></tr>"
        f"{rows}{more}</table>"
    )


def summary_html(state: PairViewerState) -> str:
    """The one-line summary shown above the controls (read by the browser check)."""
    return f"<span class='midsurf-summary'>{html.escape(state.summary_text())}</span>"


class PairViewer:
    """Face-pair viewer for one model.

    Parameters
    ----------
    model
        A :class:`midsurf_lib.brep.Model`.
    scores : float array [N, N], optional
        Symmetric pair scores; without them the viewer shows and edits the annotations.
    theta : float
        Initial threshold.
    annotations : iterable of (i, j), optional
        Initial annotation set (e.g. ``sample.relations``).
    midsurface : optional
        Mid-surface mesh (see :func:`midsurf_lib.viz.scene.midsurface_mesh`).
    save_path : str or Path, optional
        Default file for "save annotations".
    backend : ``"trame"`` or ``"static"``, optional
        Overrides :func:`midsurf_lib.viz.backend.current`.
    window_size : (int, int)

    Attributes
    ----------
    state : PairViewerState
    scene : PairScene
    widget : ipywidgets.Widget
        The whole viewer (display it, or let the notebook display the viewer itself).
    """

    def __init__(
        self,
        model,
        scores: np.ndarray | None = None,
        *,
        theta: float = 0.5,
        annotations=None,
        midsurface: Any = None,
        save_path: str | os.PathLike | None = None,
        backend: str | None = None,
        window_size=(720, 520),
    ):
        self.backend = backend or _backend.current()
        self.state = PairViewerState(scores, theta, model=model, annotations=annotations)
        self.scene = PairScene(
            model,
            self.state.composition,
            scores=self.state.P,
            midsurface=midsurface,
            window_size=window_size,
            off_screen=True if self.backend == "static" else None,
            notebook=self.backend != "static",
        )
        self.save_path = save_path
        self._view = None
        self._build_controls()
        self.state.observe(self._on_state)
        self._build_view()

    # ------------------------------------------------------------------ controls
    def _build_controls(self) -> None:
        import ipywidgets as w

        s = self.state
        self.theta = w.FloatSlider(
            value=s.theta, min=0.0, max=1.0, step=0.01, description="theta",
            continuous_update=False, readout_format=".2f", disabled=not s.has_scores,
        )
        self.face = w.BoundedIntText(value=-1, min=-1, max=s.n_faces - 1, description="face", tooltip="-1: none")
        self.summary = w.HTML(summary_html(s))
        self.partners_box = w.HTML(partner_table_html(None, []))
        self.layer_boxes = {
            name: w.Checkbox(value=self.scene.visible[name], description=label, indent=False)
            for name, label in (("solid", "solid (groups)"), ("heatmap", "score heatmap"), ("midsurface", "mid-surface"))
        }
        if self.scene.mid is None:
            self.layer_boxes["midsurface"].disabled = True
        if not s.has_scores:
            self.layer_boxes["heatmap"].disabled = True
        self.mode = w.ToggleButtons(options=[("scores", "scores"), ("annotate", "annotate")], value=s.mode,
                                    description="compose")
        if not s.has_scores:
            self.mode.disabled = True
        self.other = w.BoundedIntText(value=0, min=0, max=s.n_faces - 1, description="pair with")
        self.toggle_btn = w.Button(description="add / remove relation", layout=w.Layout(width="auto"))
        self.adopt_btn = w.Button(description="start from current edges", layout=w.Layout(width="auto"))
        self.path = w.Text(value=str(self.save_path or ""), placeholder="relations.txt", description="save to")
        self.save_btn = w.Button(description="save annotations", button_style="primary")
        self.status = w.HTML("")

        self.theta.observe(lambda ch: self.state.set_theta(ch["new"]), names="value")
        self.face.observe(lambda ch: self.state.select_face(None if ch["new"] < 0 else ch["new"]), names="value")
        for name, box in self.layer_boxes.items():
            box.observe(lambda ch, name=name: self._set_layer(name, ch["new"]), names="value")
        self.mode.observe(lambda ch: self.state.set_mode(ch["new"]), names="value")
        self.toggle_btn.on_click(lambda _b: self.toggle_relation())
        self.adopt_btn.on_click(lambda _b: self.state.adopt_edges())
        self.save_btn.on_click(lambda _b: self.save())

    def _build_view(self) -> None:
        import ipywidgets as w

        if self.backend == "static":
            self._view = w.Image(value=self.scene.png_bytes(), format="png")
        else:
            self._enable_picking()
            with _backend.quiet_wasm_notice():  # the first view starts the trame server
                self._view = self.scene.plotter.show(jupyter_backend="trame", return_viewer=True)
        annotate = w.VBox(
            [w.HBox([self.mode]), w.HBox([self.other, self.toggle_btn]), self.adopt_btn,
             w.HBox([self.path, self.save_btn]), self.status],
            layout=w.Layout(border="1px solid #ddd", padding="4px"),
        )
        controls = w.VBox(
            [self.summary, self.theta, self.face, self.partners_box,
             w.HBox(list(self.layer_boxes.values())), w.HTML("<b>annotation</b>"), annotate],
            layout=w.Layout(min_width="360px"),
        )
        width = self.scene.plotter.window_size[0]
        self._view.layout = w.Layout(width=f"{width}px", min_width=f"{min(width, 360)}px", flex="0 0 auto")
        self.widget = w.HBox([self._view, controls], layout=w.Layout(flex_flow="row wrap", align_items="flex-start"))
        self.widget.add_class("midsurf-pair-viewer")

    def _enable_picking(self) -> None:
        """Click a triangle in the trame view to select its face."""
        def on_pick(_point, picker=None):
            cell = picker.GetCellId() if picker is not None else -1
            face = self.scene.pick_face(cell)
            if face is not None:
                self.face.value = face
        try:
            self.scene.plotter.enable_point_picking(
                callback=on_pick, use_picker=True, picker="cell", show_message=False,
                show_point=False, left_clicking=True,
            )
        except Exception as exc:  # noqa: BLE001 - picking is a convenience; the face box still works
            import warnings

            warnings.warn(f"3D picking unavailable: {exc}", stacklevel=2)

    # ------------------------------------------------------------------ reactions
    def _set_layer(self, name: str, on: bool) -> None:
        self.scene.set_layer(name, on, render=False)
        self._redraw()

    def _on_state(self, state: PairViewerState, what: str) -> None:
        partners = state.partners(state.selected, min_score=0.0) if state.selected is not None else []
        self.summary.value = summary_html(state)
        self.partners_box.value = partner_table_html(state.selected, partners)
        if what in ("select",) and self.face.value != (state.selected if state.selected is not None else -1):
            self.face.value = -1 if state.selected is None else state.selected
        retained = [p.face for p in partners if (p.retained if state.mode == "scores" else p.annotated)]
        self.scene.update(state.composition, scores=state.P, selected=state.selected, partners=retained, render=False)
        self._redraw()

    def redraw(self) -> None:
        """Show the scene's current state in the view (after drawing into ``scene.plotter``)."""
        self._redraw()

    def _redraw(self) -> None:
        if self._view is None:
            return
        if self.backend == "static":
            self._view.value = self.scene.png_bytes()
        else:
            self.scene.plotter.render()
            viewer = getattr(self._view, "viewer", None)
            if viewer is not None:
                viewer.update()

    # ------------------------------------------------------------------ actions
    def toggle_relation(self, i: int | None = None, j: int | None = None) -> bool:
        """Toggle ``(i, j)``; defaults: the selected face and the ``pair with`` box."""
        i = self.state.selected if i is None else i
        j = self.other.value if j is None else j
        if i is None:
            self.status.value = "<span style='color:#b00'>select a face first</span>"
            return False
        present = self.state.toggle_relation(i, j)
        self.status.value = f"relation ({min(i, j)}, {max(i, j)}) {'added' if present else 'removed'}; unsaved"
        return present

    def save(self, path: str | os.PathLike | None = None):
        """Save the annotation set (MidSurf relations file, atomic). Returns the path."""
        path = path or self.path.value or self.save_path
        if not path:
            self.status.value = "<span style='color:#b00'>give a file name</span>"
            return None
        out = self.state.save_annotations(path)
        self.status.value = f"saved {len(self.state.annotations)} relations to {html.escape(str(out))}"
        return out

    def image(self) -> np.ndarray:
        """The current 3D frame (``uint8 [H, W, 3]``)."""
        return self.scene.image()

    def _ipython_display_(self):  # pragma: no cover - needs a notebook
        from IPython.display import display

        display(self.widget)


def pair_viewer(model, scores=None, **kw) -> PairViewer:
    """Build a :class:`PairViewer` (keywords as in the class)."""
    return PairViewer(model, scores, **kw)


# ---------------------------------------------------------------------- fixed thresholds


def fixed_threshold_rule(criteria: np.ndarray, diag: float, d_max: float, n_max: float, o_min: float) -> np.ndarray:
    """The classical acceptance test of Sec. 3.2 applied to a criterion matrix.

    A pair is accepted when ``d_ij <= d_max`` (model units), ``n_ij <= n_max`` (normal
    cosine; opposing walls are near -1) and ``min(o_ij, o_ji) >= o_min``.

    Parameters
    ----------
    criteria : float [P, 4]
        ``PairFeatures.criteria`` (distance over ``L``, normal cosine, min / max overlap).
    diag : float
        ``L``, to turn ``d / L`` back into model units.

    Returns
    -------
    bool [P]
    """
    from midsurf_lib.features.bundle import CRIT_DIST, CRIT_NORMAL, CRIT_OVERLAP_MIN

    c = np.asarray(criteria, dtype=float)
    return (c[:, CRIT_DIST] * diag <= d_max) & (c[:, CRIT_NORMAL] <= n_max) & (c[:, CRIT_OVERLAP_MIN] >= o_min)


def rule_report(parts, d_max: float, n_max: float, o_min: float) -> list[dict]:
    """Per part: accepted pairs and, where labels exist, precision / recall / F1 of the rule.

    ``parts`` maps a name to ``{"criteria": [P, 4], "diag": L, "positive": bool [P] or None}``.
    """
    rows = []
    for name, part in parts.items():
        keep = fixed_threshold_rule(part["criteria"], part["diag"], d_max, n_max, o_min)
        row = {"part": name, "accepted": int(keep.sum())}
        pos = part.get("positive")
        if pos is not None:
            pos = np.asarray(pos, bool)
            tp = int((keep & pos).sum())
            p = tp / max(int(keep.sum()), 1)
            r = tp / max(int(pos.sum()), 1)
            row.update(labelled=int(pos.sum()), precision=p, recall=r, f1=2 * p * r / (p + r) if p + r else 0.0)
        rows.append(row)
    return rows


def _report_html(rows: list[dict]) -> str:
    head = "<tr><th>part</th><th>accepted</th><th>labelled</th><th>precision</th><th>recall</th><th>F1</th></tr>"
    body = "".join(
        f"<tr><td>{html.escape(r['part'])}</td><td>{r['accepted']}</td><td>{r.get('labelled', '')}</td>"
        + "".join(f"<td>{r[k]:.2f}</td>" if k in r else "<td></td>" for k in ("precision", "recall", "f1"))
        + "</tr>"
        for r in rows
    )
    return f"<table class='midsurf-rule'>{head}{body}</table>"


def threshold_explorer(parts, d_max: float = 3.0, n_max: float = -0.9, o_min: float = 0.5, d_range=(0.0, 10.0)):
    """Sliders for the three fixed thresholds and the rule's result on every part.

    The scatter shows distance against normal cosine of every pair of the first labelled
    part (support relations red) with the thresholds as lines: a multi-thickness part
    needs a distance threshold above its thickest wall, which also admits lateral pairs.
    Returns an ``ipywidgets.VBox``; ``.report`` holds the latest :func:`rule_report`.
    """
    import ipywidgets as w

    from midsurf_lib.features.bundle import CRIT_DIST, CRIT_NORMAL
    from midsurf_lib.viz.figures import criteria_scatter, figure_png

    sd = w.FloatSlider(value=d_max, min=d_range[0], max=d_range[1], step=0.05, description="d max",
                       continuous_update=False)
    sn = w.FloatSlider(value=n_max, min=-1.0, max=1.0, step=0.01, description="cos max", continuous_update=False)
    so = w.FloatSlider(value=o_min, min=0.0, max=1.0, step=0.01, description="overlap min", continuous_update=False)
    table = w.HTML()
    image = w.Image(format="png")
    shown = next((k for k, v in parts.items() if v.get("positive") is not None), next(iter(parts), None))
    box = w.VBox([w.HBox([sd, sn, so]), table, image])

    def redraw(_=None):
        box.report = rule_report(parts, sd.value, sn.value, so.value)
        table.value = _report_html(box.report)
        if shown is not None:
            part = parts[shown]
            c = np.asarray(part["criteria"])
            pos = part.get("positive")
            fig = criteria_scatter(c[:, CRIT_DIST] * part["diag"], c[:, CRIT_NORMAL],
                                   np.zeros(len(c), bool) if pos is None else pos,
                                   xlabel="distance [mm]", x_threshold=sd.value, y_threshold=sn.value, title=shown)
            fig.axes[0].set_xlim(d_range)
            image.value = figure_png(fig)

    for sl in (sd, sn, so):
        sl.observe(redraw, names="value")
    redraw()
    return box
