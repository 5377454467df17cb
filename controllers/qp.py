"""A small typed front end to the QP solvers used by the receding-horizon MPC.

Every problem has the form

.. math::

    \\min_x \\tfrac12 x^T H x + g^T x \\quad \\text{s.t.} \\quad l \\le C x \\le u ,

(``l`` = ``lower``, ``u`` = ``upper``), with ``H`` symmetric positive
definite, and every solver returns the primal solution ``x`` and the
multipliers ``z`` of the two-sided constraints with the sign convention
of both backends: ``z_i > 0`` where the upper bound is active, ``z_i < 0``
where the lower bound is, so that stationarity reads ``H x + g + C^T z = 0``.

Backends (the Python packages are imported when a solver is made):

- ``"proxsuite"``: ProxQP's dense solver (``proxsuite.proxqp.dense.QP``), from
  the same ecosystem as Pinocchio; warm-started with ``x`` and ``z``; its
  solution is polished on its active set
  (:func:`~twolink_pin.controllers.qp_polish.polish_on_active_set`), so that it is
  the same to the bit in every process (ProxQP's own last bits depend on where
  its buffers lie in memory);
- ``"osqp"``: OSQP (ADMM, sparse), warm-started with ``x`` and ``z``; the
  constraint matrix keeps one sparsity pattern (its full block pattern) so
  that its values can be updated in place.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .exceptions import InvalidParameterError
from .qp_polish import polish_on_active_set

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]

#: Names accepted by :func:`make_qp_solver`.
QP_SOLVERS: tuple[str, ...] = ("proxsuite", "osqp")
#: Default absolute tolerance per solver (OSQP's ADMM needs thousands of
#: iterations for 1e-9 without polishing, whose report cannot be silenced).
DEFAULT_EPS_ABS: dict[str, float] = {"proxsuite": 1e-9, "osqp": 1e-6}
#: Default iteration cap per solver: ProxQP's outer and inner loops each (an
#: infeasible step then costs ~0.1 s instead of seconds), OSQP's ADMM iterations.
DEFAULT_MAX_ITER: dict[str, int] = {"proxsuite": 100, "osqp": 4000}
#: Bounds at or beyond this magnitude are "no bound" (the solvers' infinity).
QP_INFINITY: float = 1e20
#: ProxQP's tolerance on a certificate of primal infeasibility.
PRIMAL_INFEASIBILITY_EPS: float = 1e-9


@dataclass(frozen=True)
class QPProblem:
    """``min 1/2 x^T H x + g^T x  s.t.  lower <= C x <= upper`` (dense arrays).

    Attributes:
        H: Hessian, shape ``(n, n)``, symmetric positive definite.
        g: linear term, shape ``(n,)``.
        C: constraint matrix, shape ``(m, n)``.
        lower: lower bounds, shape ``(m,)`` (``-inf`` allowed).
        upper: upper bounds, shape ``(m,)`` (``+inf`` allowed).
    """

    H: Matrix
    g: Vector
    C: Matrix
    lower: Vector
    upper: Vector

    def __post_init__(self) -> None:
        n = self.g.shape[0]
        m = self.lower.shape[0]
        if self.H.shape != (n, n) or self.C.shape != (m, n) or self.upper.shape != (m,):
            raise InvalidParameterError(
                "QP shapes",
                {"H": self.H.shape, "g": self.g.shape, "C": self.C.shape, "lower": m},
                f"H ({n}, {n}), C ({m}, {n}), lower and upper ({m},)",
            )

    def kkt_residuals(self, x: Vector, z: Vector) -> KKTResiduals:
        """Stationarity, primal feasibility and complementarity of ``(x, z)``.

        - stationarity: ``max |H x + g + C^T z|``;
        - primal: ``max(lower - C x, C x - upper, 0)``;
        - dual sign: how much a multiplier has the wrong sign for the bound it
          could belong to (``z > 0`` needs a finite upper bound, ``z < 0`` a
          finite lower one);
        - complementarity: ``max |z_i| * (distance of C_i x to the bound that
          z_i's sign selects)``.
        """
        Cx = self.C @ x
        stationarity = float(np.abs(self.H @ x + self.g + self.C.T @ z).max(initial=0.0))
        gap = np.maximum(self.lower - Cx, Cx - self.upper)
        primal = float(np.maximum(gap, 0.0).max(initial=0.0))
        upper = np.where(np.abs(self.upper) < QP_INFINITY, self.upper, np.inf)
        lower = np.where(np.abs(self.lower) < QP_INFINITY, self.lower, -np.inf)
        zp, zm = np.maximum(z, 0.0), np.maximum(-z, 0.0)
        wrong_sign = np.where(np.isinf(upper), zp, 0.0) + np.where(np.isinf(lower), zm, 0.0)
        gap_u = np.where(zp > 0, np.abs(upper - Cx), 0.0)
        gap_l = np.where(zm > 0, np.abs(Cx - lower), 0.0)
        comp = np.nan_to_num(zp * gap_u + zm * gap_l, nan=np.inf, posinf=np.inf)
        return KKTResiduals(
            stationarity=stationarity,
            primal=primal,
            dual_sign=float(wrong_sign.max(initial=0.0)),
            complementarity=float(comp.max(initial=0.0)),
        )


@dataclass(frozen=True)
class KKTResiduals:
    """Residuals of the KKT conditions (see :meth:`QPProblem.kkt_residuals`)."""

    stationarity: float
    primal: float
    dual_sign: float
    complementarity: float

    def max(self) -> float:
        """The largest of the four residuals."""
        return max(self.stationarity, self.primal, self.dual_sign, self.complementarity)


@dataclass(frozen=True)
class QPResult:
    """What a solver returned.

    Attributes:
        x: primal solution, shape ``(n,)``.
        z: constraint multipliers, shape ``(m,)`` (``> 0``: upper bound active).
        status: the backend's status, in words (``"solved"``, ``"primal infeasible"``...).
        solved: True when the backend reports a solution to its tolerance.
        iterations: the backend's iteration count.
        solve_time: wall-clock time of the backend call [s] (update and solve).
        polished: True when ``x, z`` are the backend's solution polished on its
            active set (reproducible to the bit), False when they are the backend's own.
    """

    x: Vector
    z: Vector
    status: str
    solved: bool
    iterations: int
    solve_time: float
    polished: bool = False


class QPSolver(ABC):
    """A solver for a sequence of QPs of fixed sizes and a fixed Hessian.

    :meth:`setup` takes the first problem; each :meth:`solve` then takes the
    new linear term, constraint matrix and bounds and an optional warm start.
    """

    def __init__(self, eps_abs: float, max_iter: int) -> None:
        self.eps_abs = _positive("eps_abs", eps_abs)
        if not (isinstance(max_iter, int) and max_iter > 0):
            raise InvalidParameterError("max_iter", max_iter, "an integer > 0")
        self.max_iter = max_iter

    @abstractmethod
    def setup(self, H: Matrix, n_constraints: int) -> None:
        """Prepare for problems with Hessian ``H`` and ``n_constraints`` rows."""

    @abstractmethod
    def solve(
        self,
        g: Vector,
        C: Matrix,
        lower: Vector,
        upper: Vector,
        x0: Vector | None = None,
        z0: Vector | None = None,
    ) -> QPResult:
        """Solve with the Hessian of :meth:`setup`; ``x0, z0``: warm start."""


class ProxsuiteSolver(QPSolver):
    """ProxQP, dense backend (``proxsuite.proxqp.dense``), its solutions polished.

    ``polish``: polish each solution on its active set (default; see
    :mod:`twolink_pin.controllers.qp_polish`); False returns ProxQP's own.
    """

    name = "proxsuite"

    def __init__(self, eps_abs: float, max_iter: int, polish: bool = True) -> None:
        super().__init__(eps_abs, max_iter)
        self.polish = bool(polish)

    def setup(self, H: Matrix, n_constraints: int) -> None:
        from proxsuite import proxqp

        self._proxqp = proxqp
        self.H = np.ascontiguousarray(H)
        H_inv = np.linalg.inv(self.H)
        self._H_inv = 0.5 * (H_inv + H_inv.T)
        self.n = H.shape[0]
        self.m = n_constraints
        self._qp = None

    def _make(self, g: Vector, C: Matrix, lower: Vector, upper: Vector) -> None:
        proxqp = self._proxqp
        qp = proxqp.dense.QP(self.n, 0, self.m)
        qp.settings.eps_abs = self.eps_abs
        qp.settings.eps_rel = 0.0
        # The default certificate tolerance (1e-4) declared feasible steps with
        # velocity limits infeasible after a warm start; a tight one does not.
        qp.settings.eps_primal_inf = PRIMAL_INFEASIBILITY_EPS
        qp.settings.max_iter = self.max_iter
        qp.settings.max_iter_in = self.max_iter
        qp.settings.verbose = False
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START
        qp.init(self.H, g, None, None, C, lower, upper)
        self._qp = qp

    def solve(self, g, C, lower, upper, x0=None, z0=None) -> QPResult:
        start = time.perf_counter()
        lower, upper = _finite(lower), _finite(upper)
        if self._qp is None:
            self._make(g, C, lower, upper)
        else:
            self._qp.update(g=g, C=C, l=lower, u=upper)
        qp = self._qp
        x0 = np.zeros(self.n) if x0 is None else x0
        z0 = np.zeros(self.m) if z0 is None else z0
        qp.solve(x0, None, z0)
        elapsed = time.perf_counter() - start
        info = qp.results.info
        status = info.status
        x, z = np.array(qp.results.x), np.array(qp.results.z)
        solved = status == self._proxqp.QPSolverOutput.PROXQP_SOLVED
        solved = bool(solved) and bool(np.isfinite(x).all())
        polished = None
        if solved and self.polish:
            polished = polish_on_active_set(self._H_inv, g, C, lower, upper, x, z, self.eps_abs)
            if polished is not None:
                x, z = polished
        return QPResult(
            x=x,
            z=z,
            status=_proxsuite_words(status),
            solved=solved,
            iterations=int(info.iter),
            solve_time=elapsed,
            polished=polished is not None,
        )


class OsqpSolver(QPSolver):
    """OSQP (``osqp``), with the constraint matrix's values updated in place."""

    name = "osqp"
    #: Entries of ``C`` that may be non-zero (``None``: all), set by :func:`make_qp_solver`.
    structure: NDArray[np.bool_] | None = None

    def setup(self, H: Matrix, n_constraints: int) -> None:
        import osqp
        import scipy.sparse as sparse

        self._osqp = osqp
        self._sparse = sparse
        self.P = sparse.triu(sparse.csc_matrix(H), format="csc")
        self.n = H.shape[0]
        self.m = n_constraints
        self._solver = None
        self._pattern: tuple[Vector, Vector] | None = None

    def _make(self, g, C, lower, upper) -> None:
        sparse = self._sparse
        # Keep every entry that may ever be non-zero (the caller's block pattern).
        mask = np.ones(C.shape, dtype=bool) if self.structure is None else self.structure
        rows, cols = np.nonzero(mask)
        A = sparse.csc_matrix((C[rows, cols], (rows, cols)), shape=C.shape)
        A.sort_indices()
        coo = A.tocoo()
        # CSC order of the stored entries, to update the values with Ax.
        order = np.lexsort((coo.row, coo.col))
        self._pattern = (coo.row[order], coo.col[order])
        solver = self._osqp.OSQP()
        solver.setup(
            self.P, g, A, lower, upper,
            verbose=False, eps_abs=self.eps_abs, eps_rel=0.0, max_iter=self.max_iter,
            polishing=False, warm_starting=True, check_termination=5,
        )  # fmt: skip
        self._solver = solver

    def solve(self, g, C, lower, upper, x0=None, z0=None) -> QPResult:
        start = time.perf_counter()
        lower, upper = _finite(lower), _finite(upper)
        if self._solver is None:
            self._make(g, C, lower, upper)
        else:
            rows, cols = self._pattern
            self._solver.update(q=g, l=lower, u=upper, Ax=np.ascontiguousarray(C[rows, cols]))
        if x0 is not None or z0 is not None:
            self._solver.warm_start(
                x=np.zeros(self.n) if x0 is None else x0,
                y=np.zeros(self.m) if z0 is None else z0,
            )
        res = self._solver.solve(raise_error=False)
        elapsed = time.perf_counter() - start
        status = str(res.info.status)
        solved = status == "solved"
        x = np.array(res.x, dtype=float) if res.x is not None else np.full(self.n, np.nan)
        z = np.array(res.y, dtype=float) if res.y is not None else np.full(self.m, np.nan)
        return QPResult(
            x=x,
            z=z,
            status=status,
            solved=solved and bool(np.all(np.isfinite(x))),
            iterations=int(res.info.iter),
            solve_time=elapsed,
        )


def make_qp_solver(
    name: str,
    *,
    eps_abs: float | None = None,
    max_iter: int | None = None,
    structure: NDArray[np.bool_] | None = None,
    polish: bool = True,
) -> QPSolver:
    """A solver by name (one of :data:`QP_SOLVERS`).

    Args:
        name: ``"proxsuite"`` or ``"osqp"``.
        eps_abs: absolute tolerance on the primal and dual residuals
            (default :data:`DEFAULT_EPS_ABS`).
        max_iter: iteration cap, a capped run is reported as not solved
            (default :data:`DEFAULT_MAX_ITER`).
        structure: for OSQP, the entries of ``C`` that may be non-zero (the
            sparsity pattern kept for in-place updates); default all.
        polish: for proxsuite, polish each solution on its active set (reproducible to
            the bit in every process); False: ProxQP's own solution.

    Raises:
        InvalidParameterError: unknown name, or a tolerance or cap out of range.
    """
    if name not in QP_SOLVERS:
        raise InvalidParameterError("solver", name, f"one of {', '.join(QP_SOLVERS)}")
    eps_abs = DEFAULT_EPS_ABS[name] if eps_abs is None else eps_abs
    max_iter = DEFAULT_MAX_ITER[name] if max_iter is None else max_iter
    if name == "proxsuite":
        return ProxsuiteSolver(eps_abs, max_iter, polish)
    solver = OsqpSolver(eps_abs, max_iter)
    solver.structure = structure
    return solver


def _finite(bound: Vector) -> Vector:
    """``bound`` clipped to +-:data:`QP_INFINITY` (two ufuncs: ``np.clip``'s wrapper costs more)."""
    return np.minimum(np.maximum(bound, -QP_INFINITY), QP_INFINITY)


_PROXSUITE_WORDS: dict[object, str] = {}


def _proxsuite_words(status) -> str:
    """ProxQP's status in words (``PROXQP_SOLVED`` -> ``"solved"``), made once per status."""
    words = _PROXSUITE_WORDS.get(status)
    if words is None:
        words = _PROXSUITE_WORDS[status] = _status_words(status.name, "PROXQP_")
    return words


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InvalidParameterError(name, value, "a finite number > 0")
    return float(value)


def _status_words(name: str, prefix: str) -> str:
    return name.removeprefix(prefix).lower().replace("_", " ")
