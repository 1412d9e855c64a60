"""Modal results, rigid-body checks and the shell-vs-solid comparison (freq-rel).

:func:`modal_result` turns ``K`` and ``M`` into a :class:`ModalResult`: it solves for
``6 * parts + n_modes`` eigenpairs (plus a few guard modes) by shift-invert
(:mod:`midsurf_lib.fea.linalg`), splits off the rigid-body modes by
``|f| < rigid_cutoff_hz`` and checks that there are exactly six, from one connected part.

:func:`compare_modes` matches the first ``n`` flexible shell modes to solid modes by the
modal assurance criterion (MAC) of their translations at the shell nodes (the solid's
P2 field is probed there), falling back to sorted order when the MAC is ambiguous, and
reports per-mode relative errors; :func:`freq_rel` is their mean, the kit's FEA metric.
:func:`modal_strain_energy` gives per-element modal strain energy for heatmaps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linear_sum_assignment

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.config import FEAConfig
from midsurf_lib.fea.linalg import shift_invert_eigsh, split_rigid

#: Number of rigid-body modes of a free-free connected 3D body.
N_RIGID = 6
#: Eigenpairs computed beyond those reported, for robustness of repeated eigenvalues.
GUARD_MODES = 4

#: A MAC match is trusted only if every matched pair has at least this MAC ...
MAC_MIN = 0.7
#: ... and beats the runner-up of its row by at least this margin.
MAC_MARGIN = 0.1


@dataclass(frozen=True)
class ModalResult:
    """Free-free modes of one model (shell or solid).

    Args:
        frequencies: flexible-mode frequencies [Hz], ascending.
        mode_shapes: M-normalised flexible mode shapes, one per column (model dofs).
        rigid_frequencies: signed frequencies of the modes below the cut-off [Hz]
            (``sign(omega^2) sqrt|omega^2| / 2 pi``), which should be ~0.
        n_dof: number of degrees of freedom.
        solve_time: wall time of the eigensolve, factorisation included [s].
        mesh_info: what was solved: kind, element, node/element counts, mesh size
            [mm], mass [kg], solver, timings.
        rigid_ok: exactly six rigid-body modes were found.
        model: the assembled model (``ShellModel`` or ``SolidModel``), used to probe
            mode shapes and compute strain energies; not compared or printed.

    Shapes:
        frequencies: [k]; mode_shapes: [n_dof, k]; rigid_frequencies: [r].
    """

    frequencies: np.ndarray
    mode_shapes: np.ndarray = field(repr=False)
    rigid_frequencies: np.ndarray
    n_dof: int
    solve_time: float
    mesh_info: dict
    rigid_ok: bool
    model: Any = field(default=None, repr=False, compare=False)

    @property
    def n_rigid(self) -> int:
        """Number of modes below the rigid-body cut-off."""
        return len(self.rigid_frequencies)

    @property
    def max_rigid_hz(self) -> float:
        """Largest ``|f|`` among the rigid-body modes [Hz] (near zero when healthy)."""
        return float(np.max(np.abs(self.rigid_frequencies))) if self.n_rigid else 0.0


def count_components(elements: np.ndarray, n_nodes: int) -> int:
    """Number of connected parts of a mesh (nodes linked through shared elements).

    Each free part contributes six rigid-body modes, so a healthy model has one.
    (The dof graph of ``K`` is no substitute: a flat plate's in-plane and bending dofs
    do not couple.)

    Args:
        elements: node indices of each element.
        n_nodes: number of nodes.

    Returns:
        The number of connected components among the nodes used by elements.

    Shapes:
        elements: [m, nodes_per_element].
    """
    from scipy.sparse.csgraph import connected_components

    el = np.asarray(elements, dtype=np.int64)
    rows = np.repeat(el[:, 0], el.shape[1] - 1)
    cols = el[:, 1:].ravel()
    graph = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_nodes, n_nodes))
    n, labels = connected_components(graph, directed=False)
    used = np.unique(el)
    return int(len(np.unique(labels[used])))


def check_rigid_body(rigid_frequencies: np.ndarray, name: str, strict: bool, n_components: int = 1) -> bool:
    """Check that exactly six modes lie below the rigid-body cut-off.

    Args:
        rigid_frequencies: frequencies of the modes below the cut-off [Hz].
        name: what was solved, for the error message.
        strict: raise instead of returning False.
        n_components: connected parts of the model (see :func:`count_components`),
            named in the error message.

    Returns:
        True when there are exactly six.

    Raises:
        MidSurfError: when ``strict`` and the count is not six (a disconnected mesh,
            a junction left open, a mechanism or spurious zero-energy modes).
    """
    n = len(rigid_frequencies)
    if n == N_RIGID and n_components == 1:
        return True
    if strict:
        if n_components > 1:
            hint = f"the mesh has {n_components} disconnected parts (a junction left open?)"
        elif n > N_RIGID:
            hint = "more than six: a mechanism or spurious zero-energy modes"
        else:
            hint = "fewer than six: the cut-off is too low or the solve did not converge"
        raise MidSurfError(
            f"{name}: found {n} rigid-body modes below the cut-off, expected {N_RIGID} ({hint}); "
            f"frequencies {np.round(rigid_frequencies, 4).tolist()} Hz"
        )
    return False


def modal_result(
    K: sp.spmatrix,
    M: sp.spmatrix,
    config: FEAConfig,
    mesh_info: dict,
    model: Any = None,
    name: str = "model",
    shift_hz: float | None = None,
    n_components: int = 1,
) -> ModalResult:
    """Solve the free-free eigenproblem and split rigid-body from flexible modes.

    Args:
        K: stiffness matrix (SI).
        M: mass matrix (SI).
        config: number of modes, cut-off, shift and eigensolver.
        mesh_info: description of the model, copied into the result (solver and
            timings are added).
        model: the assembled model to keep in the result.
        name: what was solved, for error messages.
        shift_hz: shift of the shift-invert solve [Hz]; ``None`` uses
            ``config.shift_hz`` (which must then be set).
        n_components: connected parts of the mesh (:func:`count_components`); six
            zero modes are solved for per part.

    Returns:
        The modal result.

    Shapes:
        K, M: [n, n].
    """
    shift = config.shift_hz if shift_hz is None else shift_hz
    if shift is None:
        raise MidSurfError(f"{name}: no shift given (set FEAConfig.shift_hz or pass shift_hz)")
    # Every part has six zero modes; GUARD_MODES more than needed keep ARPACK from
    # stopping before the last copy of a repeated (zero) eigenvalue has emerged.
    k = min(N_RIGID * n_components + config.n_modes + GUARD_MODES, K.shape[0] - 2)
    pairs = shift_invert_eigsh(K, M, k=k, shift_hz=shift, solver=config.eigensolver, tol=config.eig_tol)
    freqs = pairs.frequencies
    rigid, flexible = split_rigid(freqs, config.rigid_cutoff_hz)
    flexible &= np.cumsum(flexible) <= config.n_modes  # the guard modes are not reported
    ok = check_rigid_body(freqs[rigid], name, config.strict_rigid, n_components)
    info = dict(mesh_info)
    info.update(
        n_components=n_components,
        solver=pairs.solver,
        shift_hz=shift,
        factor_time_s=pairs.factor_time,
        eigensolve_time_s=pairs.solve_time,
        n_dof=K.shape[0],
    )
    return ModalResult(
        frequencies=freqs[flexible],
        mode_shapes=pairs.vectors[:, flexible],
        rigid_frequencies=freqs[rigid],
        n_dof=K.shape[0],
        solve_time=pairs.solve_time,
        mesh_info=info,
        rigid_ok=ok,
        model=model,
    )


def mac_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between two sets of real mode vectors.

    ``MAC_ij = (a_i . b_j)^2 / ((a_i . a_i)(b_j . b_j))``, in [0, 1].

    Args:
        a: first set, one mode per column.
        b: second set, one mode per column, same rows (same sample points/dofs).

    Returns:
        The MAC matrix.

    Shapes:
        a: [d, p]; b: [d, q] -> [p, q].
    """
    num = (a.T @ b) ** 2
    den = np.outer(np.sum(a * a, axis=0), np.sum(b * b, axis=0))
    return num / np.maximum(den, np.finfo(float).tiny)


@dataclass(frozen=True)
class ModeComparison:
    """First ``n`` flexible shell modes against their matched solid modes.

    Args:
        shell_hz: shell frequencies [Hz].
        solid_hz: matched solid frequencies [Hz].
        rel_errors: ``|f_shell - f_solid| / f_solid`` per mode.
        solid_index: index of the matched solid flexible mode for each shell mode.
        mac: MAC of each matched pair (NaN where it could not be computed).
        matching: ``"mac"`` or ``"sorted"`` (the fallback) .
        reason: why the fallback was used (empty for MAC matching).

    Shapes:
        all arrays: [n].
    """

    shell_hz: np.ndarray
    solid_hz: np.ndarray
    rel_errors: np.ndarray
    solid_index: np.ndarray
    mac: np.ndarray
    matching: str
    reason: str = ""

    @property
    def freq_rel(self) -> float:
        """Mean relative frequency error over the compared modes."""
        return float(np.mean(self.rel_errors))


def _shell_solid_translations(shell: ModalResult, solid: ModalResult) -> tuple[np.ndarray, np.ndarray]:
    """Shell and solid flexible-mode translations sampled at the shell nodes.

    Shell nodes the solid mesh does not contain (e.g. mid-surface points just outside
    a chamfered corner) are dropped from both.

    Returns:
        ``(shell_vec [3p, ks], solid_vec [3p, kv])`` translational dofs only.
    """
    from midsurf_lib.fea.shell import shell_translations
    from midsurf_lib.fea.solid import probe_solid_modes

    mesh = shell.model.mesh
    ts = shell_translations(shell.mode_shapes, mesh.n_nodes)  # [n, 3, ks]
    tv, found = probe_solid_modes(solid, mesh.nodes)  # [n, 3, kv], [n]
    if found.sum() < 3:
        raise MidSurfError("mode comparison: fewer than three shell nodes lie inside the solid mesh")
    ts = ts[found].reshape(-1, ts.shape[2])
    tv = tv[found].reshape(-1, tv.shape[2])
    return ts, tv


def compare_modes(shell: ModalResult, solid: ModalResult, n: int = 5) -> ModeComparison:
    """Match the first ``n`` flexible shell modes to solid modes and compare frequencies.

    The translations of all computed solid flexible modes are probed at the shell
    nodes; the MAC between the first ``n`` shell modes and those solid modes is
    assigned one-to-one (Hungarian algorithm, maximum total MAC). The MAC matching is
    used when every matched pair has ``MAC >= MAC_MIN`` and beats the second-best
    solid mode of its row by ``MAC_MARGIN``; otherwise (close or repeated
    frequencies, mode shapes that cannot be probed) the sorted order is used.

    Args:
        shell: shell modal result (from :func:`~midsurf_lib.fea.shell.shell_modes`).
        solid: solid reference (from :func:`~midsurf_lib.fea.solid.solid_modes`).
        n: number of shell modes to compare.

    Returns:
        The comparison; its ``freq_rel`` is the mean relative error.

    Raises:
        MidSurfError: when either result has fewer than ``n`` flexible modes.
    """
    if len(shell.frequencies) < n or len(solid.frequencies) < n:
        raise MidSurfError(
            f"mode comparison: need {n} flexible modes, shell has {len(shell.frequencies)}, "
            f"solid has {len(solid.frequencies)}"
        )
    fs = shell.frequencies[:n]
    index = np.arange(n)
    mac_pairs = np.full(n, np.nan)
    matching, reason = "sorted", ""
    if shell.model is None or solid.model is None:
        reason = "mode shapes not comparable: a result carries no model"
    else:
        try:
            ts, tv = _shell_solid_translations(shell, solid)
        except MidSurfError as err:
            ts = tv = None
            reason = f"mode shapes not comparable: {err}"
        if ts is not None:
            mac = mac_matrix(ts[:, :n], tv)
            rows, cols = linear_sum_assignment(-mac)
            matched = mac[rows, cols]
            others = mac.copy()
            others[rows, cols] = -np.inf
            runner_up = np.max(others, axis=1) if mac.shape[1] > 1 else np.zeros(n)
            if np.all(matched >= MAC_MIN) and np.all(matched - runner_up >= MAC_MARGIN):
                matching, index = "mac", cols
            else:
                reason = (
                    f"ambiguous MAC: matched {np.round(matched, 2).tolist()}, "
                    f"runner-up {np.round(runner_up, 2).tolist()}"
                )
            mac_pairs = mac[np.arange(n), index]
    fv = solid.frequencies[index]
    return ModeComparison(
        shell_hz=fs,
        solid_hz=fv,
        rel_errors=np.abs(fs - fv) / fv,
        solid_index=np.asarray(index),
        mac=mac_pairs,
        matching=matching,
        reason=reason,
    )


def freq_rel(shell: ModalResult, solid: ModalResult, n: int = 5) -> float:
    """Mean relative error of the first ``n`` flexible shell frequencies (MAC-matched).

    Args:
        shell: shell modal result.
        solid: solid reference.
        n: number of modes (5 in the kit's tables).

    Returns:
        ``mean_i |f_shell_i - f_solid_match(i)| / f_solid_match(i)``; see
        :func:`compare_modes` for the matching and the per-mode errors.
    """
    return compare_modes(shell, solid, n).freq_rel


def modal_strain_energy(result: ModalResult, normalize: bool = True) -> np.ndarray:
    """Modal strain energy of every element (shell triangles or solid tetrahedra).

    Args:
        result: a shell or solid modal result (its ``model`` must be set).
        normalize: scale each mode's column to sum to 1 (energy fraction per element).

    Returns:
        Energy per element and flexible mode.

    Shapes:
        -> [n_elements, k].
    """
    from midsurf_lib.fea.shell import ShellModel, shell_element_energy
    from midsurf_lib.fea.solid import SolidModel, solid_element_energy

    if isinstance(result.model, ShellModel):
        energy = shell_element_energy(result.model, result.mode_shapes)
    elif isinstance(result.model, SolidModel):
        energy = solid_element_energy(result.model, result.mode_shapes)
    else:
        raise MidSurfError("modal strain energy: the result carries no shell or solid model")
    if normalize:
        energy = energy / np.maximum(energy.sum(axis=0, keepdims=True), np.finfo(float).tiny)
    return energy
