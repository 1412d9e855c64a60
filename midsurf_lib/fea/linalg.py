"""Sparse shift-invert eigensolver for free-free modal analysis.

The generalized problem ``K phi = lambda M phi`` (``lambda = omega^2``) of a free-free
structure has six zero eigenvalues, so ``K`` itself is singular. With a negative shift
``sigma`` the operator ``A = K - sigma M`` is symmetric positive definite; ARPACK's
shift-invert mode (:func:`scipy.sparse.linalg.eigsh` with ``sigma``) needs
``A^{-1} x`` many times; with SuperLU the factorisation of ``A`` dominates the cost of
a solid reference (benchmarks/RESULTS.md, section FEA). :func:`factorize` hides the
choice of factorisation behind one function:

- ``"pardiso"``: Intel MKL PARDISO through the ``pypardiso`` package, used as a
  symmetric positive definite solver (``mtype=2``, upper triangle only);
- ``"superlu"``: :func:`scipy.sparse.linalg.splu` with a symmetric minimum-degree
  ordering, always available, the fallback;
- ``"auto"``: PARDISO when ``pypardiso`` imports and works, else SuperLU.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from midsurf_lib.errors import MidSurfError

#: PARDISO matrix type for real symmetric positive definite matrices.
_PARDISO_SPD = 2


@functools.lru_cache(maxsize=1)
def _mkl_runtime():
    """The MKL runtime library as loaded by pypardiso (searched once, then cached)."""
    import pypardiso

    return pypardiso.PyPardisoSolver().libmkl


def pardiso_available() -> bool:
    """Whether the ``pypardiso`` package (MKL PARDISO) can be imported and loaded.

    Returns:
        True when :func:`factorize` with ``"pardiso"`` can run on this machine.
    """
    try:
        _mkl_runtime()
    except Exception:  # ImportError, OSError from ctypes
        return False
    return True


def resolve_solver(name: str) -> str:
    """Map a config's eigensolver name to the factorisation actually used.

    Args:
        name: ``"auto"``, ``"pardiso"`` or ``"superlu"``.

    Returns:
        ``"pardiso"`` or ``"superlu"``.

    Raises:
        MidSurfError: for an unknown name, or ``"pardiso"`` when pypardiso is missing.
    """
    if name == "auto":
        return "pardiso" if pardiso_available() else "superlu"
    if name == "pardiso":
        if not pardiso_available():
            raise MidSurfError("eigensolver 'pardiso' requested but pypardiso/MKL is not installed")
        return name
    if name == "superlu":
        return name
    raise MidSurfError(f"unknown eigensolver {name!r}; use 'auto', 'pardiso' or 'superlu'")


class _PardisoCholesky:
    """MKL PARDISO factorisation of a real SPD matrix, solved many times.

    Calls ``pardiso`` from the MKL runtime that the ``pypardiso`` package loads
    (``PyPardisoSolver().libmkl``), with 0-based CSR indices of the upper triangle
    kept from the factorisation, so each solve (phase 33) costs only the triangular
    solves; ``pypardiso.spsolve`` itself would re-check and re-index the matrix on
    every call.
    """

    def __init__(self, A: sp.spmatrix):
        import ctypes

        lib = _mkl_runtime()
        self._ct = ctypes
        self._pardiso = lib.pardiso
        self._pardiso.restype = None
        i32 = ctypes.POINTER(ctypes.c_int32)
        self._pardiso.argtypes = [
            ctypes.POINTER(ctypes.c_int64),  # pt: internal handle
            i32,  # maxfct
            i32,  # mnum
            i32,  # mtype
            i32,  # phase
            i32,  # n
            ctypes.c_void_p,  # a: values
            i32,  # ia: row pointers
            i32,  # ja: column indices
            i32,  # perm
            i32,  # nrhs
            i32,  # iparm
            i32,  # msglvl
            ctypes.c_void_p,  # b
            ctypes.c_void_p,  # x
            i32,  # error
        ]
        upper = sp.triu(A, format="csr")
        upper.sum_duplicates()
        upper.sort_indices()
        self.n = upper.shape[0]
        self.data = np.ascontiguousarray(upper.data, dtype=np.float64)
        self.indptr = np.ascontiguousarray(upper.indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(upper.indices, dtype=np.int32)
        self.pt = np.zeros(64, dtype=np.int64)
        self.iparm = np.zeros(64, dtype=np.int32)
        self.iparm[0] = 1  # iparm(1): user-supplied values below
        self.iparm[1] = 2  # iparm(2): METIS nested-dissection ordering
        self.iparm[7] = 0  # iparm(8): no iterative refinement (each step costs a solve)
        self.iparm[9] = 13  # iparm(10): pivot perturbation 1e-13
        self.iparm[34] = 1  # iparm(35): zero-based indices
        self._call(12, np.zeros(self.n))
        self._alive = True

    def _call(self, phase: int, b: np.ndarray) -> np.ndarray:
        ct = self._ct
        b = np.asfortranarray(b, dtype=np.float64)
        x = np.zeros_like(b)
        nrhs = 1 if b.ndim == 1 else b.shape[1]
        err = ct.c_int32(0)
        i32 = ct.POINTER(ct.c_int32)
        self._pardiso(
            self.pt.ctypes.data_as(ct.POINTER(ct.c_int64)),
            ct.byref(ct.c_int32(1)),  # maxfct
            ct.byref(ct.c_int32(1)),  # mnum
            ct.byref(ct.c_int32(_PARDISO_SPD)),
            ct.byref(ct.c_int32(phase)),
            ct.byref(ct.c_int32(self.n)),
            self.data.ctypes.data,
            self.indptr.ctypes.data_as(i32),
            self.indices.ctypes.data_as(i32),
            None,  # perm
            ct.byref(ct.c_int32(nrhs)),
            self.iparm.ctypes.data_as(i32),
            ct.byref(ct.c_int32(0)),  # msglvl
            b.ctypes.data,
            x.ctypes.data,
            ct.byref(err),
        )
        if err.value != 0:
            raise MidSurfError(f"PARDISO failed in phase {phase} with error {err.value}")
        return np.ascontiguousarray(x)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``A^{-1} b`` for one or several right-hand sides."""
        return self._call(33, b)

    def __del__(self):  # release PARDISO's internal memory
        if getattr(self, "_alive", False):
            self._alive = False
            try:
                self._call(-1, np.zeros(self.n))
            except Exception:
                pass


def factorize(A: sp.spmatrix, solver: str = "auto") -> Callable[[np.ndarray], np.ndarray]:
    """Factorise a sparse symmetric positive definite matrix once, return its solve.

    Args:
        A: sparse SPD matrix (any scipy format).
        solver: ``"auto"``, ``"pardiso"`` or ``"superlu"`` (see module docstring).

    Returns:
        A function ``solve(b)`` returning ``A^{-1} b``.

    Shapes:
        A: [n, n]; b: [n] or [n, k] -> same shape.
    """
    name = resolve_solver(solver)
    if name == "pardiso":
        return _PardisoCholesky(A).solve
    # Minimum degree on A^T + A with symmetric mode suits a symmetric matrix: about 40%
    # less fill than splu's default COLAMD on the P2 elasticity matrices of the kit.
    lu = spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    return lu.solve


@dataclass(frozen=True)
class Eigenpairs:
    """All eigenpairs returned by one shift-invert solve, sorted by eigenvalue.

    Args:
        eigenvalues: ``omega^2`` [rad^2/s^2], ascending.
        vectors: M-orthonormal eigenvectors, one per column.
        solver: factorisation used (``"pardiso"`` or ``"superlu"``).
        factor_time: seconds spent factorising ``K - sigma M``.
        solve_time: seconds for the whole eigensolve (factorisation included).

    Shapes:
        eigenvalues: [k]; vectors: [n, k].
    """

    eigenvalues: np.ndarray
    vectors: np.ndarray
    solver: str
    factor_time: float
    solve_time: float

    @property
    def frequencies(self) -> np.ndarray:
        """Signed frequencies ``sign(lambda) sqrt(|lambda|) / (2 pi)`` [Hz], shape [k]."""
        lam = self.eigenvalues
        return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)


def shift_invert_eigsh(
    K: sp.spmatrix,
    M: sp.spmatrix,
    k: int,
    shift_hz: float = 1.0,
    solver: str = "auto",
    tol: float = 0.0,
) -> Eigenpairs:
    """Lowest ``k`` eigenpairs of ``K phi = omega^2 M phi`` by shift-invert Lanczos.

    The shift is ``sigma = -(2 pi shift_hz)^2 < 0``, so ``K - sigma M`` is SPD even for
    a free-free ``K``, and the eigenvalues nearest ``sigma`` are the lowest ones,
    rigid-body modes first.

    Args:
        K: symmetric positive semi-definite stiffness matrix.
        M: symmetric positive definite mass matrix.
        k: number of eigenpairs.
        shift_hz: magnitude of the (negative) shift, as a frequency [Hz].
        solver: factorisation of ``K - sigma M`` (see :func:`factorize`).
        tol: ARPACK's relative tolerance on the Ritz values (0: machine precision).

    Returns:
        The eigenpairs, ascending, and the timings.

    Raises:
        MidSurfError: ``k`` too large for ``n``, or a factorisation or ARPACK failure
            (one line).

    Shapes:
        K, M: [n, n]; result vectors [n, k].
    """
    n = K.shape[0]
    if k >= n - 1:
        raise MidSurfError(f"eigensolve: {k} modes requested from a model with only {n} dofs")
    sigma = -((2.0 * np.pi * shift_hz) ** 2)
    name = resolve_solver(solver)
    t0 = time.perf_counter()
    A = (K - sigma * M).tocsc()
    try:
        try:
            solve = factorize(A, name)
        except MidSurfError:
            if solver != "auto":
                raise
            name = "superlu"  # "auto": PARDISO installed but failed on this matrix
            solve = factorize(A, name)
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise MidSurfError(f"factorisation of K - sigma M ({n} dofs) failed ({exc})") from None
    t1 = time.perf_counter()
    op = spla.LinearOperator((n, n), matvec=solve, dtype=float)
    v0 = np.random.default_rng(0).standard_normal(n)
    try:
        lam, vec = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=op, v0=v0, tol=tol)
    except (spla.ArpackError, spla.ArpackNoConvergence) as exc:  # one line, not ARPACK's paragraph
        why = str(exc).split(". ")[0].strip().rstrip(".")
        raise MidSurfError(f"eigensolve of {k} modes from {n} dofs failed ({why})") from None
    t2 = time.perf_counter()
    order = np.argsort(lam)
    return Eigenpairs(
        eigenvalues=lam[order],
        vectors=vec[:, order],
        solver=name,
        factor_time=t1 - t0,
        solve_time=t2 - t0,
    )


def split_rigid(frequencies: np.ndarray, cutoff_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks of rigid-body (``|f| < cutoff``) and flexible modes.

    Args:
        frequencies: signed frequencies [Hz].
        cutoff_hz: rigid-body cut-off [Hz].

    Returns:
        ``(rigid, flexible)`` boolean masks.

    Shapes:
        frequencies: [k] -> two [k] masks.
    """
    f = np.asarray(frequencies, dtype=float)
    rigid = np.abs(f) < cutoff_hz
    return rigid, ~rigid
