"""The FEA case study (paper Sec. 6.5): what different compositions of one part cost downstream.

For each part: one solid reference (P2 tetrahedra, :func:`~midsurf_lib.fea.solid.solid_modes`),
then, for every composition (MidSurfNet's and alternatives from the rule-based outcome
set), the shell model built by :func:`~midsurf_lib.midsurface.build_midsurface`, its
free-free modes, freq-rel against the solid with MAC matching, per-mode errors and the
modal strain energy per element (mode 1, as the energy fraction of each element).

:func:`run_case` returns a :class:`CaseRow` per composition; :func:`case_figure` draws the
rows (one model per row: freq-rel in the titles, per-mode error bars on a row-shared axis,
strain-energy heatmaps on a row-shared colour scale); :func:`write_case` saves the figure,
a Markdown/JSON table and the raw rows, which :func:`regenerate` redraws without solving.
"""

from __future__ import annotations

import json
import textwrap
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["CaseRow", "run_case", "case_figure", "write_case", "regenerate"]


@dataclass
class CaseRow:
    """One composition of one part, compared with the part's solid reference."""

    model: str
    label: str
    n_groups: int
    freq_rel: float
    rel_errors: list
    shell_hz: list
    solid_hz: list
    matching: str
    shell_dof: int
    solid_dof: int
    shell_s: float
    solid_s: float
    n_components: int
    max_gap_mm: float
    nodes: list = field(repr=False, default_factory=list)
    triangles: list = field(repr=False, default_factory=list)
    energy: list = field(repr=False, default_factory=list)
    error: str = ""
    family: str = ""  # the part's generator family, when known (tables and titles)


def run_case(step_path, model, compositions: dict, thickness_mm: float, config=None, midsurface_config=None) -> list[CaseRow]:
    """Solid reference once, then one shell model per composition (label -> Composition).

    ``config`` is the :class:`~midsurf_lib.fea.config.FEAConfig` of both models and
    ``midsurface_config`` the :class:`~midsurf_lib.midsurface.MidSurfaceConfig` of the
    shells (element size; the default, one element per thickness, is coarse for thick
    plates).

    A composition whose shell cannot be built or solved (e.g. an open junction that
    leaves more than six rigid modes) gives a row with ``error`` set, not an exception.
    """
    from midsurf_lib.fea.config import FEAConfig
    from midsurf_lib.fea.compare import compare_modes, modal_strain_energy
    from midsurf_lib.fea.shell import ShellMesh, shell_modes
    from midsurf_lib.fea.solid import solid_modes
    from midsurf_lib.midsurface import build_midsurface

    config = config or FEAConfig()
    t0 = time.perf_counter()
    solid = solid_modes(step_path, thickness_mm, config=config)
    solid_s = time.perf_counter() - t0
    rows = []
    for label, comp in compositions.items():
        base = dict(model=model.name, label=label, n_groups=len(comp.groups), solid_dof=int(solid.n_dof), solid_s=solid_s)
        try:
            t0 = time.perf_counter()
            shell_model = build_midsurface(model, comp, config=midsurface_config)
            shell = shell_modes(ShellMesh.from_midsurface(shell_model), config=config)
            shell_s = time.perf_counter() - t0
            cmp = compare_modes(shell, solid, n=5)
            energy = modal_strain_energy(shell)[:, 0]
            gaps = [float(g[2]) for g in shell_model.gaps]
            rows.append(CaseRow(
                **base, freq_rel=cmp.freq_rel, rel_errors=cmp.rel_errors.tolist(), shell_hz=cmp.shell_hz.tolist(),
                solid_hz=cmp.solid_hz.tolist(), matching=cmp.matching, shell_dof=int(shell.n_dof), shell_s=shell_s,
                n_components=int(shell_model.n_components), max_gap_mm=max(gaps, default=0.0),
                nodes=shell_model.nodes.tolist(), triangles=shell_model.triangles.tolist(), energy=energy.tolist(),
            ))  # fmt: skip
        except MidSurfError as exc:
            rows.append(CaseRow(**base, freq_rel=float("nan"), rel_errors=[], shell_hz=[], solid_hz=[], matching="",
                                shell_dof=0, shell_s=0.0, n_components=0, max_gap_mm=float("nan"), error=str(exc)))  # fmt: skip
    return rows


def case_figure(rows_by_model: dict):
    """One row per model: per-mode error bars (row-shared axis) and strain-energy heatmaps."""
    import matplotlib.tri as mtri
    from matplotlib.figure import Figure

    n_rows = len(rows_by_model)
    n_cols = 1 + max(len(r) for r in rows_by_model.values())
    fig = Figure(figsize=(3.2 * n_cols, 2.9 * n_rows), constrained_layout=True)
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, squeeze=False))
    for r, (name, rows) in enumerate(rows_by_model.items()):
        ax = axes[r, 0]
        ok = [row for row in rows if not row.error]
        width = 0.8 / max(1, len(ok))
        ymax = max((max(row.rel_errors) for row in ok), default=0.0) * 100
        for k, row in enumerate(ok):
            x = np.arange(len(row.rel_errors)) + (k - (len(ok) - 1) / 2) * width
            ax.bar(x, 100 * np.asarray(row.rel_errors), width, label=f"{row.label}: {100 * row.freq_rel:.2f}%")
        ax.axhline(ymax, ls="--", lw=0.8, color="0.3")
        family = next((row.family for row in rows if row.family), "")
        ax.set_title(f"{name}{f' ({family})' if family else ''}: per-mode error", fontsize=9)
        ax.set_xlabel("flexible mode")
        ax.set_ylabel("|f_shell - f_solid| / f_solid [%]")
        ax.legend(fontsize=7)
        vmax = max((max(row.energy) for row in ok), default=1.0)
        for c, row in enumerate(rows, start=1):
            a = axes[r, c]
            a.set_axis_off()
            if row.error:
                why = textwrap.fill(row.error, 38, max_lines=6, placeholder=" ...")
                a.text(0.5, 0.5, f"{row.label}\nfailed:\n{why}", ha="center", va="center", fontsize=7)
                continue
            p = np.asarray(row.nodes)
            # view along the smallest principal direction of the mid-surface
            c0 = p - p.mean(0)
            _, _, vt = np.linalg.svd(c0, full_matrices=False)
            uv = c0 @ vt[:2].T
            tri = mtri.Triangulation(uv[:, 0], uv[:, 1], np.asarray(row.triangles))
            a.tripcolor(tri, facecolors=np.asarray(row.energy), cmap="Reds", vmin=0.0, vmax=vmax)
            a.set_aspect("equal")
            a.set_title(f"{row.label}: freq-rel {100 * row.freq_rel:.2f}%\n{row.n_groups} groups", fontsize=8)
        for c in range(len(rows) + 1, n_cols):
            axes[r, c].set_axis_off()
    fig.suptitle("Free-free modal check: shell models of different compositions vs the solid reference")
    return fig


def _table(rows_by_model: dict) -> str:
    lines = ["| model | family | composition | groups | freq-rel | max mode error | shell DOF | solid DOF | DOF ratio "
             "| solid s | shell s | time ratio (solid/shell) | matching |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"]  # fmt: skip
    for rows in rows_by_model.values():
        for r in rows:
            head = f"| {r.model} | {r.family or '-'} | {r.label} | {r.n_groups} |"
            if r.error:
                why = r.error.replace("|", "/")
                lines.append(f"{head} failed | - | - | {r.solid_dof:,} | - | {r.solid_s:.1f} | - | - | {why} |")
                continue
            lines.append(
                f"{head} {100 * r.freq_rel:.2f}% | {100 * max(r.rel_errors):.2f}% | {r.shell_dof:,} | {r.solid_dof:,} | "
                f"{r.solid_dof / r.shell_dof:.1f} | {r.solid_s:.1f} | {r.shell_s:.1f} | "
                f"{r.solid_s / max(r.shell_s, 1e-9):.1f} | {r.matching} |"
            )
    return "\n".join(lines)


def write_case(out_dir, figures_dir, rows_by_model: dict, command: str | list = "") -> None:
    """Save the raw rows (``out_dir/rows.json``), the figure and the table.

    ``command``: the command that solved the rows, or a list of them when the parts were
    solved by different calls (a resumed case study)."""
    from midsurf_lib.dataset import atomic_write_text

    out = Path(out_dir)
    data = {"command": command, "rows": {m: [asdict(r) for r in rows] for m, rows in rows_by_model.items()}}
    atomic_write_text(out / "rows.json", json.dumps(data, default=float) + "\n")
    regenerate(out, figures_dir)


def commands_phrase(command: str | list) -> str:
    """"Command: `a`" or "Commands: `a`; `b`" for the call(s) that produced a result
    (captions here and in :mod:`midsurf_lib.experiments`)."""
    cmds = [command] if isinstance(command, str) else list(command)
    return f"Command{'s' if len(cmds) > 1 else ''}: " + "; ".join(f"`{c}`" for c in cmds)


def regenerate(out_dir, figures_dir) -> None:
    """Redraw ``figures/fea_case.png`` and ``figures/tables/fea_case.md`` from ``rows.json``."""
    from midsurf_lib.dataset import atomic_write_text
    from midsurf_lib.io import write_with  # atomic, as viz.figures.save_figure (fea sits below viz)

    src = Path(out_dir) / "rows.json"
    if not src.exists():
        return
    data = json.loads(src.read_text())
    rows = {m: [CaseRow(**r) for r in rs] for m, rs in data["rows"].items()}
    fig = case_figure(rows)
    write_with(Path(figures_dir) / "fea_case.png", lambda tmp: fig.savefig(tmp, format="png", dpi=150))
    caption = (
        "FEA case study (measured here): free-free modes of the shell model built from each composition "
        "against one P2 solid reference per part (two tetrahedra through the thinnest wall). 'rule-based A' and "
        "'B' are the two most frequent distinct groupings, other than MidSurfNet's, that the rule-based pipelines "
        "return for the part over processing orders and thresholds. freq-rel: mean relative error of the first "
        "five flexible frequencies; matching 'mac' pairs modes by MAC, 'sorted' by order where the MAC matching is ambiguous. "
        + commands_phrase(data.get("command", ""))
        + "."
    )
    atomic_write_text(Path(figures_dir) / "tables" / "fea_case.md", caption + "\n\n" + _table(rows) + "\n")
