"""The shell-vs-solid comparison: MAC matching, per-mode errors, freq-rel, strain energy.

:func:`compare_modes` matches the first ``n`` flexible shell modes to solid modes by the
modal assurance criterion (MAC) of their translations at the shell nodes (the solid's
P2 field is probed there), falling back to sorted order when the MAC is ambiguous, and
reports per-mode relative errors; :func:`freq_rel` is their mean, the kit's FEA metric.
:func:`modal_strain_energy` gives per-element modal strain energy for heatmaps.

This module uses both solvers (:mod:`midsurf_lib.fea.shell`, :mod:`midsurf_lib.fea.solid`),
which share only :mod:`midsurf_lib.fea.modal`; nothing below imports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from midsurf_lib.errors import MidSurfError
from midsurf_lib.fea.modal import ModalResult
from midsurf_lib.fea.shell import SHELL_DOF, AssembledShell, shell_element_energy, shell_translations
from midsurf_lib.fea.solid import SolidModel, probe_solid_modes, solid_element_energy

__all__ = ["MAC_MIN", "MAC_MARGIN", "SPURIOUS_MAC", "ModeComparison", "mac_matrix", "shell_solid_translations", "compare_modes",
           "freq_rel", "modal_strain_energy"]  # fmt: skip

#: A MAC match is trusted only if every matched pair has at least this MAC ...
MAC_MIN = 0.7
#: ... and beats the runner-up of its row by at least this margin.
MAC_MARGIN = 0.1
#: A shell mode whose MAC with every solid mode is below this looks like no solid mode at
#: all (a near-mechanism, a loose flap): it is excluded and the next shell mode compared.
SPURIOUS_MAC = 0.3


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
        shell_index: index of each compared shell flexible mode (``0..n-1`` unless
            modes were excluded).
        excluded: shell modes left out as spurious, ``(index, Hz, best MAC)`` each.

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
    shell_index: np.ndarray | None = None
    excluded: tuple = ()

    @property
    def freq_rel(self) -> float:
        """Mean relative frequency error over the compared modes."""
        return float(np.mean(self.rel_errors))


def shell_solid_translations(shell: ModalResult, solid: ModalResult) -> tuple[np.ndarray, np.ndarray]:
    """Shell and solid flexible-mode translations sampled at the shell nodes.

    Shell nodes the solid mesh does not contain (e.g. mid-surface points just outside
    a chamfered corner) are dropped from both. The shell's dofs are the first ``6 n`` of
    its mode vectors (all of them for a shell, the shell part of a shell with tied lumps,
    :mod:`midsurf_lib.fea.mixed`).

    Returns:
        ``(shell_vec [3p, ks], solid_vec [3p, kv])`` translational dofs only.
    """
    mesh = shell.model.mesh
    ts = shell_translations(shell.mode_shapes[: SHELL_DOF * mesh.n_nodes], mesh.n_nodes)  # [n, 3, ks]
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
    frequencies, mode shapes that cannot be probed) the sorted order is used, and
    ``reason`` says why. Shell modes whose MAC with every solid mode is below
    :data:`SPURIOUS_MAC` (a near-mechanism the solid does not have) are excluded before
    the matching when enough modes are left (they are listed in ``excluded``; the
    comparison then holds the next shell modes).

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
    keep = np.arange(n)
    index = np.arange(n)
    mac_pairs = np.full(n, np.nan)
    matching, reason, excluded = "sorted", "", ()
    if shell.model is None or solid.model is None:
        reason = "mode shapes not comparable: a result carries no model"
    else:
        try:
            ts, tv = shell_solid_translations(shell, solid)
        except MidSurfError as err:
            ts = tv = None
            reason = f"mode shapes not comparable: {err}"
        if ts is not None:
            full = mac_matrix(ts, tv)  # every computed shell mode against every solid mode
            best = full.max(axis=1)
            spurious = np.flatnonzero(best < SPURIOUS_MAC)
            good = np.flatnonzero(best >= SPURIOUS_MAC)
            if len(spurious) and len(good) >= n and spurious[0] < good[n - 1]:
                keep = good[:n]
                excluded = tuple((int(i), float(shell.frequencies[i]), float(best[i])) for i in spurious if i < keep[-1])
            mac = full[keep]
            rows, cols = linear_sum_assignment(-mac)
            matched = mac[rows, cols]
            others = mac.copy()
            others[rows, cols] = -np.inf
            runner_up = np.max(others, axis=1) if mac.shape[1] > 1 else np.zeros(n)
            if np.all(matched >= MAC_MIN) and np.all(matched - runner_up >= MAC_MARGIN):
                matching, index = "mac", cols
            else:
                if excluded:  # the fallback compares the first n modes in order, nothing excluded
                    keep, excluded, mac = np.arange(n), (), full[:n]
                reason = (
                    f"ambiguous MAC: matched {np.round(matched, 2).tolist()}, "
                    f"runner-up {np.round(runner_up, 2).tolist()}"
                )
            mac_pairs = mac[np.arange(n), index]
    fs = shell.frequencies[keep]
    fv = solid.frequencies[index]
    return ModeComparison(
        shell_hz=fs,
        solid_hz=fv,
        rel_errors=np.abs(fs - fv) / fv,
        solid_index=np.asarray(index),
        mac=mac_pairs,
        matching=matching,
        reason=reason,
        shell_index=np.asarray(keep),
        excluded=excluded,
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
    if isinstance(result.model, AssembledShell):
        energy = shell_element_energy(result.model, result.mode_shapes)
    elif isinstance(result.model, SolidModel):
        energy = solid_element_energy(result.model, result.mode_shapes)
    else:
        raise MidSurfError("modal strain energy: the result carries no shell or solid model")
    if normalize:
        energy = energy / np.maximum(energy.sum(axis=0, keepdims=True), np.finfo(float).tiny)
    return energy
