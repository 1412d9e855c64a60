"""Free-free modal check of a shell against its solid reference, and its table and figure.

The shell (pyfe3d Tria3DSG) and, when its estimated size fits the budget
(:func:`estimate_solid_dof`), the solid (P2 tetrahedra) are solved free-free, their
modes matched by MAC; rigid-body modes are counted on both.
"""

from __future__ import annotations

import time

import numpy as np

from midsurf_lib.errors import MidSurfError

__all__ = ["SOLID_DOF_PER_VOLUME", "MECHANISM_ENERGY_SHARE", "MECHANISM_GAP", "estimate_solid_dof", "near_mechanisms",
           "modal_check", "matching_text", "modal_markdown", "modal_figure", "lumps_figure"]

#: P2 solid degrees of freedom per ``V / h^3`` (measured on gmsh meshes of real parts:
#: 48-49 at one element through the thickness, 31 at two); used to skip solids that do
#: not fit the budget before meshing them.
SOLID_DOF_PER_VOLUME = 50.0


def estimate_solid_dof(volume_mm3: float, h_mm: float) -> int:
    """Rough P2 solid DOF count of a gmsh mesh at size ``h``: ``50 V / h^3``."""
    return int(SOLID_DOF_PER_VOLUME * float(volume_mm3) / float(h_mm) ** 3)


def _rigid_summary(res) -> dict:
    return {"n_rigid": int(res.n_rigid), "max_rigid_hz": float(res.max_rigid_hz), "rigid_ok": bool(res.rigid_ok),
            "n_components": int(res.mesh_info.get("n_components", 1))}  # fmt: skip


def _comparison(sres, vres, n_modes: int, out_a: dict, out_b: dict) -> tuple[dict | None, list | None]:
    """The per-mode comparison of a shell-like result with the solid, and the MAC matrix."""
    from midsurf_lib.fea import compare_modes, mac_matrix
    from midsurf_lib.fea.compare import shell_solid_translations

    n = min(int(n_modes), len(sres.frequencies), len(vres.frequencies))
    if n < 1:
        return None, None
    cmp = compare_modes(sres, vres, n=n)
    table = {
        "modes": [{"mode": k + 1, "shell_mode": int(cmp.shell_index[k]) + 1, "shell_hz": float(cmp.shell_hz[k]),
                   "solid_hz": float(cmp.solid_hz[k]),
                   "solid_mode": int(cmp.solid_index[k]) + 1, "rel_error": float(cmp.rel_errors[k]),
                   "mac": float(cmp.mac[k])} for k in range(n)],  # fmt: skip
        "freq_rel": cmp.freq_rel,
        "max_rel_error": float(np.max(cmp.rel_errors)),
        "matching": cmp.matching,
        "reason": cmp.reason,
        "excluded": [{"shell_mode": i + 1, "hz": hz, "best_mac": round(m, 3)} for i, hz, m in cmp.excluded],
        "dof_ratio": out_b["n_dof"] / out_a["n_dof"],
        "time_ratio": out_b["seconds"] / max(out_a["seconds"], 1e-9),
    }
    try:
        ts, tv = shell_solid_translations(sres, vres)
        rows = int(cmp.shell_index[-1]) + 1  # the compared modes and any excluded below them
        mac = mac_matrix(ts[:, :rows], tv[:, : max(n, min(tv.shape[1], n + 2))]).tolist()
    except MidSurfError:
        mac = None
    return table, mac


#: A shell mode with more than this share of its strain energy in 1 % of the elements
#: (at least three) is a near-mechanism: a flap or a piece held by a few elements.
MECHANISM_ENERGY_SHARE = 0.5
#: ... or the first elastic mode below this fraction of the second.
MECHANISM_GAP = 0.25


def near_mechanisms(sres, n_modes: int) -> list:
    """Shell modes that look like near-mechanisms (no labels, no solid needed).

    A mode is flagged when more than :data:`MECHANISM_ENERGY_SHARE` of its strain energy
    lies in the 1 % of the elements (at least three) that carry the most, or, for the
    first elastic mode, when it is below :data:`MECHANISM_GAP` times the second.

    Returns
    -------
    list of dict
        ``mode`` (1-based elastic mode), ``hz``, ``energy_share`` (in the top 1 %),
        ``ratio_next`` (this frequency over the next one), ``why``.
    """
    from midsurf_lib.fea import modal_strain_energy

    f = np.asarray(sres.frequencies, float)
    k = min(int(n_modes) + 2, len(f))
    if k == 0:
        return []
    try:
        energy = modal_strain_energy(sres)[:, :k]
    except MidSurfError:
        return []
    top = max(3, int(round(0.01 * energy.shape[0])))
    share = np.sort(energy, axis=0)[-top:].sum(axis=0)
    out = []
    for i in range(k):
        ratio = float(f[i] / f[i + 1]) if i + 1 < len(f) and f[i + 1] > 0 else None
        why = []
        if share[i] > MECHANISM_ENERGY_SHARE:
            why.append(f"{100 * share[i]:.0f} % of its strain energy in {top} elements")
        if i == 0 and ratio is not None and ratio < MECHANISM_GAP:
            why.append(f"{ratio:.2f} times the next mode")
        if why:
            out.append({"mode": i + 1, "hz": float(f[i]), "energy_share": round(float(share[i]), 3),
                        "ratio_next": None if ratio is None else round(ratio, 4), "why": "; ".join(why)})  # fmt: skip
    return out


def _per_component(shell, cfg, note) -> dict:
    """Free-free modes of each connected piece of the shell on its own (``--allow-open``):
    six rigid-body modes per piece, and its first elastic frequencies."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from midsurf_lib.fea import ShellMesh, shell_modes

    mesh = ShellMesh.from_midsurface(shell)
    tris, n = mesh.triangles, len(mesh.nodes)
    r, c = np.concatenate([tris[:, 0], tris[:, 1]]), np.concatenate([tris[:, 1], tris[:, 2]])
    _, lab = connected_components(coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n)), directed=False)
    tri_lab = lab[tris[:, 0]]
    pieces = []
    for k in np.unique(tri_lab):
        sel = tri_lab == k
        used, inv = np.unique(tris[sel], return_inverse=True)
        note(f"solving piece {len(pieces) + 1} ({int(sel.sum())} triangles)")
        try:
            res = shell_modes(ShellMesh(mesh.nodes[used], inv.reshape(-1, 3), mesh.thickness[sel]), config=cfg)
        except MidSurfError as exc:
            pieces.append({"piece": len(pieces) + 1, "n_triangles": int(sel.sum()), "error": str(exc)[:200]})
            continue
        pieces.append({"piece": len(pieces) + 1, "n_triangles": int(sel.sum()), "n_rigid": int(res.n_rigid),
                       "n_dof": int(res.n_dof), "frequencies_hz": res.frequencies.tolist()})  # fmt: skip
    return {"pieces": pieces, "n_rigid": sum(p.get("n_rigid", 0) for p in pieces), "n_components": len(pieces),
            "n_dof": sum(p.get("n_dof", 0) for p in pieces), "rigid_ok": all(p.get("n_rigid") == 6 for p in pieces),
            "frequencies_hz": sorted(f for p in pieces for f in p.get("frequencies_hz", []))}  # fmt: skip


def _mixed(step_path, shell_mesh, vres, h_fit, cfg, volume_mm3: float, walls=None,
           narrow_width: float | None = None, tie_refine: int | None = None) -> tuple[dict, object]:  # fmt: skip
    """The shell with its lateral material as tied P2 lumps, on the solid reference's
    tetrahedra when there is one (else a mesh at ``h_fit``); with ``walls`` (the group
    id of each triangle), patches narrower than ``narrow_width`` thicknesses (``None``:
    the default of :mod:`midsurf_lib.fea.mixed`) are lumped too; the triangles that carry
    ties are split in four ``tie_refine`` times (``None``: the default there)."""
    from midsurf_lib.fea import mesh_step
    from midsurf_lib.fea.mixed import NARROW_WIDTH, TIE_REFINE, mixed_modes

    t0 = time.perf_counter()
    tets = vres.model.mesh if vres is not None else mesh_step(step_path, h_fit)
    width = NARROW_WIDTH if narrow_width is None else float(narrow_width)
    levels = TIE_REFINE if tie_refine is None else int(tie_refine)
    mres = mixed_modes(shell_mesh, tets, config=cfg, walls=walls, narrow_width=width, tie_refine=levels)
    info = mres.mesh_info
    return {"frequencies_hz": mres.frequencies.tolist(), "n_dof": int(mres.n_dof), "seconds": time.perf_counter() - t0,
            "mass_kg": float(info["mass_kg"]), "n_lump_tets": info["n_lump_tets"], "n_tets": int(tets.n_tets),
            "lateral_volume_mm3": float(info["lateral_volume_mm3"]), "n_tied_nodes": info["n_tied_nodes"],
            "n_narrow_triangles": info["n_narrow_triangles"], "narrow_width": width, "tie_refine": info["tie_refine"],
            "n_shell_triangles": int(info["n_elements"]),
            "lump_volume_share": float(info["lateral_volume_mm3"]) / volume_mm3 if volume_mm3 > 0 else None,
            "max_tie_mm": float(info["max_tie_mm"]), "tet_mesh_size_mm": float(tets.mesh_size_mm),
            **_rigid_summary(mres)}, mres  # fmt: skip


def modal_check(step_path, model, shell, thickness_mm: float, n_modes: int = 6, shell_only: bool = False,
                max_solid_dof: int = 500_000, solid_h_factors=(0.5, 1.0, 1.5), eig_tol: float = 1e-8,
                lumps: bool = False, narrow_width: float | None = None, tie_refine: int | None = None,
                progress=None) -> dict:
    """Free-free modes of a shell model and (budget permitting) of its solid reference.

    Parameters
    ----------
    step_path : path
        The STEP file (the solid reference is meshed from it).
    model : Model
    shell : midsurf_lib.midsurface.ShellModel
    thickness_mm : float
        Thinnest relevant wall; the solid mesh size is ``f * thickness_mm`` for the
        first factor ``f`` in ``solid_h_factors`` whose estimated DOF count
        (:func:`estimate_solid_dof`) fits ``max_solid_dof`` (P2 tetrahedra are within
        about 0.5 % in bending at one element through the thickness, see
        ``../shared/notes/fea-probe.md``); when none fits, the solid is skipped.
    n_modes : int
        Elastic modes compared.
    shell_only : bool
        Skip the solid reference.
    lumps : bool
        Also solve the shell with the material it leaves out (bosses, blocks, lateral
        flanges) as tied P2 lumps (:mod:`midsurf_lib.fea.mixed`), meshed with the solid
        reference's tetrahedra (or at the reference's size when it is not solved), and
        compare it with the solid as well.
    narrow_width : float or None
        With ``lumps``: wall patches narrower than this many thicknesses are lumped
        too (``None``: :data:`midsurf_lib.fea.mixed.NARROW_WIDTH`; 0: none).
    tie_refine : int or None
        With ``lumps``: times the shell triangles that carry ties are split in four
        (``None``: :data:`midsurf_lib.fea.mixed.TIE_REFINE`; 0: none).
    progress : callable or None
        Called with a one-line message as each long stage starts (the CLI prints them on
        stderr).

    A shell in several pieces is solved piece by piece (six rigid-body modes each, the
    count under ``shell["pieces"]``) and not compared with the solid, which is one body.
    Shell modes that look like near-mechanisms are listed under
    ``shell["near_mechanisms"]`` (:func:`near_mechanisms`).

    Returns
    -------
    dict
        ``shell`` and ``solid`` (frequencies, rigid-body count, DOF, seconds) and, with
        both, ``comparison`` (per-mode shell/solid frequency, relative error, MAC,
        matching, ``freq_rel`` over the compared modes) and ``mac`` (matrix); with
        ``lumps``, ``mixed`` and ``comparison_mixed`` likewise. The modal results
        themselves are under ``_results`` (not JSON).
    """
    from midsurf_lib.fea import FEAConfig, ShellMesh, shell_modes, solid_modes

    # four modes beyond those compared: room to exclude spurious ones (fea.compare.SPURIOUS_MAC)
    cfg = FEAConfig(n_modes=int(n_modes) + 4, strict_rigid=False, eig_tol=eig_tol)
    note = progress or (lambda msg: None)
    out: dict = {"model": model.name, "n_modes": int(n_modes)}
    t0 = time.perf_counter()
    smesh = ShellMesh.from_midsurface(shell)
    if int(getattr(shell, "n_components", 1)) > 1:
        note(f"shell in {shell.n_components} pieces: solving each piece on its own (no comparison with the solid)")
        out["shell"] = {**_per_component(shell, cfg, note), "seconds": time.perf_counter() - t0}
        out["solid"] = {"skipped": f"the shell is in {shell.n_components} pieces; the solid is one body"}
        out["_results"] = {}
        return out
    note(f"solving the shell ({6 * smesh.n_nodes} DOF)")
    sres = shell_modes(smesh, config=cfg)
    out["shell"] = {"frequencies_hz": sres.frequencies.tolist(), "n_dof": int(sres.n_dof),
                    "seconds": time.perf_counter() - t0, "mass_kg": float(sres.mesh_info["mass_kg"]), **_rigid_summary(sres),
                    "near_mechanisms": near_mechanisms(sres, n_modes)}  # fmt: skip
    results = {"shell": sres}
    fits: list = []
    if shell_only:
        out["solid"] = {"skipped": "--shell-only"}
    else:
        vol = float(model.volume)
        fits = [f * thickness_mm for f in solid_h_factors if estimate_solid_dof(vol, f * thickness_mm) <= max_solid_dof]
        if not fits:
            est = estimate_solid_dof(vol, solid_h_factors[-1] * thickness_mm)
            out["solid"] = {"skipped": f"estimated {est} DOF at h = {solid_h_factors[-1] * thickness_mm:.3g} mm "
                                       f"exceeds the budget of {max_solid_dof} DOF"}  # fmt: skip
        else:
            t0 = time.perf_counter()
            vres, errors = None, []
            # gmsh sometimes fails on a real part's surface mesh at one size (overlapping
            # facets) and not at a slightly smaller one: try 0.85 h, then the next size
            tries = [x for h0 in fits[:2] for x in (h0, 0.85 * h0)]
            for h in tries:
                note(f"meshing and solving the solid reference (P2 tetrahedra, h {h:.3g} mm, "
                     f"about {estimate_solid_dof(vol, h)} DOF)")  # fmt: skip
                try:
                    # solid_modes meshes at thickness_mm / 2: pass 2 h to get elements of size h
                    vres = solid_modes(step_path, thickness_mm=2.0 * h, config=cfg)
                    break
                except MidSurfError as exc:
                    errors.append(f"h {h:.3g} mm: {exc}")
                    if "gmsh failed" not in str(exc):
                        break
            if vres is None:
                out["solid"] = {"skipped": "solid reference failed: " + "; ".join(errors)}
            else:
                if errors:
                    out["solid_retries"] = errors
                out["solid"] = {"frequencies_hz": vres.frequencies.tolist(), "n_dof": int(vres.n_dof),
                                "seconds": time.perf_counter() - t0, "mesh_size_mm": h,
                                "n_tets": int(vres.mesh_info["n_elements"]), "mesher": vres.mesh_info.get("mesher", "delaunay"),
                                "mass_kg": float(vres.mesh_info["mass_kg"]),
                                **_rigid_summary(vres)}  # fmt: skip
                results["solid"] = vres
    if lumps:
        vres = results.get("solid")
        if vres is None and (shell_only or not fits):
            out["mixed"] = {"skipped": "no tetrahedral mesh within the budget" if not shell_only else "--shell-only"}
        else:
            note("solving the shell with lumps")
            try:
                out["mixed"], results["mixed"] = _mixed(step_path, ShellMesh.from_midsurface(shell), vres,
                                                        fits[0] if vres is None else None, cfg, float(model.volume),
                                                        walls=getattr(shell, "group_id", None),
                                                        narrow_width=narrow_width, tie_refine=tie_refine)  # fmt: skip
            except MidSurfError as exc:
                out["mixed"] = {"skipped": f"shell with lumps failed: {exc}"}
    if "solid" in results:
        note("matching the modes by MAC")
        for key, res_key in (("comparison", "shell"), ("comparison_mixed", "mixed")):
            if res_key in results:
                table, mac = _comparison(results[res_key], results["solid"], n_modes, out[res_key], out["solid"])
                if table is not None:
                    out[key] = table
                    out["mac" if res_key == "shell" else "mac_mixed"] = mac
    out["_results"] = results
    return out


def matching_text(cmp: dict) -> str:
    """How the modes of a comparison were matched, in one line (report and figure)."""
    if cmp["matching"] == "mac":
        text = "matched by MAC (every pair's MAC in the table)"
    else:
        text = f"NOT matched by MAC: sorted order used instead ({cmp['reason']})"
    ex = cmp.get("excluded") or []
    if ex:
        text += "; spurious shell mode(s) excluded: " + ", ".join(
            f"{e['shell_mode']} ({e['hz']:.3g} Hz, best MAC {e['best_mac']:.2f})" for e in ex)  # fmt: skip
    return text


def _mode_table(res: dict, cmp: dict | None, label: str) -> list:
    """Markdown lines: one row per compared mode and the freq-rel summary (or the shell's
    frequencies alone when there is no comparison)."""
    if not cmp:
        lines = [f"| mode | {label} [Hz] |", "|---:|---:|"]
        return lines + [f"| {k + 1} | {f:.2f} |" for k, f in enumerate(res["shell"]["frequencies_hz"][: res["n_modes"]])]
    lines = [f"| mode | {label} mode | {label} [Hz] | solid [Hz] | solid mode | rel. error | MAC |",
             "|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for m in cmp["modes"]:
        lines.append(f"| {m['mode']} | {m.get('shell_mode', m['mode'])} | {m['shell_hz']:.2f} | {m['solid_hz']:.2f} | "
                     f"{m['solid_mode']} | {100 * m['rel_error']:.2f} % | {m['mac']:.3f} |")
    return lines + ["", f"freq-rel (mean of {len(cmp['modes'])} modes) = {100 * cmp['freq_rel']:.2f} %, "
                        f"max {100 * cmp['max_rel_error']:.2f} %; {matching_text(cmp)}; DOF ratio solid/{label} "
                        f"{cmp['dof_ratio']:.1f}, time ratio {cmp['time_ratio']:.1f}"]  # fmt: skip


def modal_markdown(res: dict) -> str:
    """Markdown table of :func:`modal_check` (one row per elastic mode)."""
    sh, so = res["shell"], res.get("solid", {})
    lines = [f"### Free-free modes: {res['model']}", ""]
    lines.append(f"- shell: {sh['n_dof']} DOF, {sh['seconds']:.1f} s, {sh['n_rigid']} rigid-body modes "
                 f"({sh['n_components']} component(s))")
    for p in sh.get("pieces", []):
        lines.append(f"  - piece {p['piece']}: {p['n_triangles']} triangles, " + (
            f"error: {p['error']}" if "error" in p else
            f"{p['n_rigid']} rigid-body modes, first elastic " + ", ".join(f"{f:.4g}" for f in p["frequencies_hz"][:3]) + " Hz"))  # fmt: skip
    for m in sh.get("near_mechanisms", []):
        lines.append(f"- NEAR-MECHANISM: shell mode {m['mode']} ({m['hz']:.4g} Hz): {m['why']}")
    if sh["n_rigid"] != 6 * sh["n_components"]:
        lines.append(f"- WARNING: {sh['n_rigid']} rigid-body modes for {sh['n_components']} component(s), expected "
                     f"{6 * sh['n_components']}: a mechanism (pieces held together at a few nodes) or a "
                     "spurious zero-energy mode; the comparison below is not trustworthy")  # fmt: skip
    if "skipped" in so:
        lines.append(f"- solid: skipped ({so['skipped']})")
    else:
        mesher = "" if so.get("mesher", "delaunay") == "delaunay" else f", {so['mesher']} mesher"
        lines.append(f"- solid: {so['n_dof']} DOF (P2 tets, h {so['mesh_size_mm']:.3g} mm{mesher}), {so['seconds']:.1f} s, "
                     f"{so['n_rigid']} rigid-body modes")
    mx = res.get("mixed")
    if mx is not None:
        if "skipped" in mx:
            lines.append(f"- shell with lumps: skipped ({mx['skipped']})")
        else:
            lines.append(f"- shell with lumps: {mx['n_dof']} DOF, {mx['seconds']:.1f} s, {mx['n_lump_tets']} of "
                         f"{mx['n_tets']} tetrahedra kept as lumps ({mx['lateral_volume_mm3']:.4g} mm^3"
                         + (f", {100 * mx['lump_volume_share']:.1f} % of the solid" if mx.get("lump_volume_share") else "") + "), "
                         + (f"{mx['n_narrow_triangles']} triangles of narrow patches lumped, " if mx.get("n_narrow_triangles") else "")
                         + (f"{mx['n_shell_triangles']} shell triangles after splitting the tied ones "
                            f"{mx['tie_refine']} time(s), " if mx.get("tie_refine") else "")
                         + f"{mx['n_tied_nodes']} nodes tied (up to {mx['max_tie_mm']:.3g} mm from the shell), "
                         f"{mx['n_rigid']} rigid-body modes ({mx['n_components']} component(s))")  # fmt: skip
    lines.append("")
    lines += _mode_table(res, res.get("comparison"), "shell")
    if res.get("comparison_mixed"):
        lines += ["", "Shell with lumps against the solid:", ""]
        lines += _mode_table(res, res["comparison_mixed"], "lumps")
    return "\n".join(lines) + "\n"


def modal_figure(res: dict):
    """Frequency bars (shell vs solid) and the MAC matrix, as a matplotlib Figure."""
    from matplotlib.figure import Figure

    cmp = res.get("comparison")
    mac = res.get("mac")
    fig = Figure(figsize=(9.5 if mac else 5.5, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 2 if mac else 1, squeeze=False)[0]
    ax = axes[0]
    n = res["n_modes"]
    fs = np.asarray(res["shell"]["frequencies_hz"][:n])
    x = np.arange(1, len(fs) + 1)
    if cmp:
        fv = np.array([m["solid_hz"] for m in cmp["modes"]])
        fs = np.array([m["shell_hz"] for m in cmp["modes"]])
        x = np.arange(1, len(fs) + 1)
        mcmp = res.get("comparison_mixed")
        series = [(cmp, "shell (mid-surface)", "#3060c0")] + ([(mcmp, "shell + lumps", "#d08020")] if mcmp else [])
        width = 0.8 / (1 + len(series))
        ax.bar(x - 0.4 + 0.5 * width, fv, width, label="solid (P2 tets)", color="0.55")
        for s, (c, label, colour) in enumerate(series, 1):
            fc = np.array([m["shell_hz"] for m in c["modes"]])
            xs = x[: len(fc)] - 0.4 + (s + 0.5) * width
            ax.bar(xs, fc, width, label=label, color=colour)
            for xi, m in zip(xs, c["modes"]):
                ax.annotate(f"{100 * m['rel_error']:.1f}%", (xi, m["shell_hz"]), ha="center", va="bottom", fontsize=6)
        extra = f", with lumps {100 * mcmp['freq_rel']:.2f} %" if mcmp else ""
        how = "MAC-matched" if cmp["matching"] == "mac" else "NOT MAC-matched: sorted order"
        if cmp.get("excluded"):
            how += f"; shell mode(s) {', '.join(str(e['shell_mode']) for e in cmp['excluded'])} excluded as spurious"
        ax.set_title(f"{res['model']}: freq-rel {100 * cmp['freq_rel']:.2f} %{extra}\n({how})", fontsize=8)
    else:
        ax.bar(x, fs, 0.6, label="shell (mid-surface)", color="#3060c0")
        ax.set_title(f"{res['model']}: shell modes (no solid reference)", fontsize=9)
    ax.set_xlabel("elastic mode")
    ax.set_ylabel("frequency [Hz]")
    ax.set_xticks(x)
    ax.legend(fontsize=7, loc="upper left")
    if mac:
        ax2 = axes[1]
        m = np.asarray(mac)
        im = ax2.imshow(m, vmin=0, vmax=1, cmap="viridis", origin="upper")
        ax2.set_xticks(range(m.shape[1]), [str(k + 1) for k in range(m.shape[1])])
        ax2.set_yticks(range(m.shape[0]), [str(k + 1) for k in range(m.shape[0])])
        ax2.set_xlabel("solid mode")
        ax2.set_ylabel("shell elastic mode")
        ax2.set_title("MAC (translations at shell nodes)", fontsize=9)
        fig.colorbar(im, ax=ax2, label="MAC")
    return fig


def lumps_figure(mixed, title: str = ""):
    """Where the lumps are: the shell's triangles and the lump tetrahedra's centroids in
    three axis views, as a matplotlib Figure.

    Args:
        mixed: the shell-with-lumps result (``modal_check(..., lumps=True)["_results"]["mixed"]``).
        title: figure title (the part's name).
    """
    from matplotlib.collections import PolyCollection
    from matplotlib.figure import Figure

    model = mixed.model
    mesh = model.mesh
    tri = mesh.nodes[mesh.triangles]
    cen = None if model.lumps is None else model.lumps.mesh.points[model.lumps.mesh.tets].mean(axis=1)
    fig = Figure(figsize=(12, 4.2), constrained_layout=True)
    axes = fig.subplots(1, 3)
    for ax, (i, j, name) in zip(axes, ((0, 1, "top (x-y)"), (0, 2, "front (x-z)"), (1, 2, "side (y-z)"))):
        ax.add_collection(PolyCollection(tri[:, :, [i, j]], facecolor="#3060c0", edgecolor="none", alpha=0.25,
                                         label="shell (mid-surface)"))  # fmt: skip
        if cen is not None:
            ax.scatter(cen[:, i], cen[:, j], s=1.5, color="#d08020", label="lump tetrahedra (centroids)")
        ax.autoscale()
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("xyz"[i] + " [mm]")
        ax.set_ylabel("xyz"[j] + " [mm]")
    axes[0].legend(fontsize=7, loc="best", markerscale=4)
    share = mixed.mesh_info.get("lateral_volume_mm3", 0.0)
    fig.suptitle(f"{title}: shell and the material it leaves out, kept as tied lumps ({share:.4g} mm^3)", fontsize=10)
    return fig
