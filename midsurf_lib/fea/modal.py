"""Modal results and rigid-body checks, shared by the shell and the solid solvers.

:func:`modal_result` turns ``K`` and ``M`` into a :class:`ModalResult`: it solves for
``6 * parts + n_modes`` eigenpairs (plus a few guard modes) by shift-invert
(:mod:`midsurf_lib.fea.linalg`), splits off the rigid-body modes by
``|f| < rigid_cutoff_hz`` and checks that there are exactly six, from one connected part.
The shell-vs-solid comparison (MAC matching, freq-rel) is in :mod:`midsurf_lib.fea.compare`,
which sits above both solvers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.config import FEAConfig
from midsurf_lib.fea.linalg import shift_invert_eigsh, split_rigid

#: Number of rigid-body modes of a free-free connected 3D body.
N_RIGID = 6
#: Eigenpairs computed beyond those reported, for robustness of repeated eigenvalues.
GUARD_MODES = 4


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
        model: the assembled model (``AssembledShell`` or ``SolidModel``), used to probe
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


def max_modes(n_dof: int) -> int:
    """Most eigenpairs the shift-invert solve computes reliably from ``n_dof`` dofs.

    ARPACK builds ``2 k + 1`` Lanczos vectors; when that reaches ``n_dof`` the Krylov
    space of a model with repeated (rigid-body) eigenvalues closes up and the solve
    fails ("could not build an Arnoldi factorization", seen on a shell of 8 nodes and
    48 dofs asked for 40 modes), so ``k <= (n_dof - 2) // 2``. Near that bound a model
    with many zero-energy dofs can still fail (the same shell failed from ``k = 21`` on);
    :func:`modal_result` then says so in one line.

    >>> max_modes(48)
    23
    """
    return max((int(n_dof) - 2) // 2, 0)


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
    k = min(N_RIGID * n_components + config.n_modes + GUARD_MODES, max_modes(K.shape[0]))
    if k < N_RIGID * n_components + config.n_modes:
        most = max(max_modes(K.shape[0]) - N_RIGID * n_components, 0)
        raise MidSurfError(
            f"{name}: a model of {K.shape[0]} dofs gives at most {most} elastic modes, fewer than asked for "
            f"(the eigensolver needs more than twice as many dofs as modes, {N_RIGID * n_components} rigid-body "
            "modes included); ask for fewer modes or use a finer mesh"
        )
    try:
        pairs = shift_invert_eigsh(K, M, k=k, shift_hz=shift, solver=config.eigensolver, tol=config.eig_tol)
    except MidSurfError as exc:
        few = "; few dofs for the modes asked: ask for fewer modes or use a finer mesh" if 4 * k > K.shape[0] else ""
        raise MidSurfError(f"{name}: {exc}{few}") from None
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
