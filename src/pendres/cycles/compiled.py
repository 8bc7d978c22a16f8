"""The collocation system of :mod:`.collocation`, compiled: residual, Jacobian blocks, solves.

The reference implementation (:func:`.collocation.residual`, :func:`.collocation.jacobian`,
:func:`.collocation.monodromy`) evaluates the model's numpy field at the Gauss points, builds
a new flow object for every parameter value and factorises the whole sparse Jacobian with
SuperLU at every Newton step. Here the same equations are evaluated by one compiled kernel per
right-hand side, on the model's compiled kernel ``rhs(t, y, p, out)`` (the one the
Runge-Kutta core integrates), and the linear systems are solved by condensation:

* **Evaluation** (:func:`evaluator`). For each Gauss point the right-hand side is called
  n + 1 times with complex arguments (complex step: ``f(x + i eps e_b, p)`` and
  ``f(x, p + i eps dp/dq)``): the real part is f, the imaginary parts / eps are the columns of
  the Jacobian and df/dq, exact to rounding for a kernel built from arithmetic (every slow
  flow is polynomial). :class:`System` checks this once per mesh against the model's own
  numpy Jacobian, so a kernel that is not analytic is never trusted silently.
* **Condensation** (:func:`condense`). On mesh interval j the m n collocation equations tie
  the interval's first node x_j, its m - 1 interior nodes and the next mesh node x_{j+1};
  with ``Ar`` the (m n, m n) block of the interior nodes and x_{j+1} (well conditioned: the
  derivative matrix of the interval, perturbed by h T J), ``[interior; x_{j+1}] = S_j x_j +
  U_j z + Ar^{-1} b_j`` (z the period and parameter corrections). The N relations
  ``x_{j+1} = S'_j x_j + ...`` are the condensed system of AUTO; ``S'_{N-1} ... S'_0`` is the
  monodromy matrix (the same product as :func:`.collocation.monodromy`).
* **Solve** (:func:`bordered_solve`). The condensed cyclic system in (x_0 ... x_{N-1}, z)
  plus the border rows (phase condition, pseudo-arclength or amplitude row, each reduced
  through the interior-node relations) is one dense system of N n + e unknowns (98 for the
  default mesh and n = 4), solved by banded LU with partial pivoting (:func:`_chain`); the
  interior nodes follow by back-substitution. Neither the per-interval inverses nor the
  elimination of the chain x_1 ... x_{N-1} depends on the border rows or the right-hand side:
  one condensation and one elimination serve the Newton step, the tangent and every chord
  iteration at that Jacobian, each solve replaying the elimination's row operations on its
  right-hand side and border rows (:func:`_chain_solve`, a fraction of the elimination).

Why a dense solve of the condensed system and not a product of the S'_j (single shooting):
the product loses digits as the monodromy's largest over smallest multiplier, which is huge
near a homoclinic orbit; the N-interval system keeps each interval short, as multiple
shooting does.

Why the right-hand side is a global of the evaluation kernel: numba's disk cache keys on
the pickled closure, which a dispatcher does not pickle to the same bytes twice, so
:func:`evaluator` binds it as the global ``RHS`` of a fresh copy of the function with the
right-hand side's fingerprint as a closure constant (as ``integrate.make_stepper`` does).
"""

from __future__ import annotations

import types
import weakref

import numpy as np

from ..integrate import fingerprint
from ..jit import njit, resolve, say
from . import collocation as col

#: Step of the complex-step derivatives (any tiny number: no subtraction, no cancellation).
EPS = 1e-30


def _evaluate_template(KEY):
    """The evaluation kernel's Python function; ``RHS`` is a global bound by :func:`evaluator`."""

    def evaluate(Y, T, p, dp, L, D, h, phase_index, want_jac, R, A, cT, cq, ph):
        """Collocation residual and Jacobian blocks at (Y, T, q) (module doc).

        Y (N m, n) node values; T period; p (k,) parameters of ``RHS`` at q, dp (k,) their
        derivative in q; L, D (m, m + 1) Lagrange basis and its derivative at the Gauss
        points; h (N,) interval widths; phase_index: the component k of the phase condition
        f_k(Y[0]) = 0. Outputs: R (N m n + 1,) the residual h (x' - T f) at the Gauss points
        (row (j, k, a) = (j m + k) n + a) and the phase; A (N, m n, (m + 1) n) the blocks
        d R_j / d (nodes of interval j) (column (i, b) = i n + b); cT, cq (N, m n) the
        columns dR/dT, dR/dq; ph (n + 1,) the phase row d f_k(Y[0]) / d (Y[0], q).
        ``want_jac`` False: R only (one call of ``RHS`` per point instead of n + 1).

        ``RHS`` (inlined by numba where it is called) is called at one place only: a loop
        over the N m Gauss points and then Y[0] (the phase condition's point), and at each
        over the complex-step directions (e_0 ... e_{n-1}, then dp/dq), or the point alone
        without the Jacobian; each inlined copy of the complex right-hand side is a large
        part of this kernel's compile.
        """
        KEY  # noqa: B018  (a closure constant: numba's cache key of this specialisation)
        N = h.shape[0]
        m = L.shape[0]
        n = Y.shape[1]
        Nm = N * m
        k_p = p.shape[0]
        x = np.empty(n, np.complex128)
        out = np.empty(n, np.complex128)
        pc = np.empty(k_p, np.complex128)
        Jl = np.empty((n, n))
        fl = np.empty(n)
        fq = np.empty(n)
        nd = n + 1 if want_jac else 1
        for g in range(Nm + 1):
            j = g // m
            k = g - j * m
            if g < Nm:
                # x at Gauss point k of interval j
                for a in range(n):
                    s = 0.0
                    for i in range(m + 1):
                        s += L[k, i] * Y[(j * m + i) % Nm, a]
                    x[a] = s
            else:
                # the phase condition's point Y[0]
                for a in range(n):
                    x[a] = Y[0, a]
            for c in range(k_p):
                pc[c] = p[c]
            for d in range(nd):
                if want_jac:
                    if d < n:
                        x[d] += 1j * EPS
                    else:
                        for c in range(k_p):
                            pc[c] = p[c] + 1j * EPS * dp[c]
                RHS(0.0, x, pc, out)
                if not want_jac:
                    for a in range(n):
                        fl[a] = out[a].real
                elif d < n:
                    x[d] = x[d].real
                    for a in range(n):
                        Jl[a, d] = out[a].imag / EPS
                        fl[a] = out[a].real
                else:
                    for a in range(n):
                        fq[a] = out[a].imag / EPS
            if g == Nm:
                R[Nm * n] = fl[phase_index]
                if want_jac:
                    for b in range(n):
                        ph[b] = Jl[phase_index, b]
                    ph[n] = fq[phase_index]
                continue
            hj = h[j]
            row = g * n
            for a in range(n):
                dd = 0.0
                for i in range(m + 1):
                    dd += D[k, i] * Y[(j * m + i) % Nm, a]
                R[row + a] = dd - hj * T * fl[a]
                if not want_jac:
                    continue
                cT[j, k * n + a] = -hj * fl[a]
                cq[j, k * n + a] = -hj * T * fq[a]
                for i in range(m + 1):
                    w = hj * T * L[k, i]
                    for b in range(n):
                        A[j, k * n + a, i * n + b] = -w * Jl[a, b]
                    A[j, k * n + a, i * n + a] += D[k, i]

    return evaluate


_EVALUATORS: dict = {}


def evaluator(rhs):
    """The compiled :func:`_evaluate_template` of the right-hand side ``rhs`` (memoised)."""
    key = fingerprint(rhs)
    kern = _EVALUATORS.get(key)
    if kern is None:
        proto = _evaluate_template(key)
        rhs = resolve(rhs)      # numba loaded: the globals then hold dispatchers, not stand-ins
        scope = dict(globals())
        scope["RHS"] = rhs
        fn = types.FunctionType(proto.__code__, scope, proto.__name__, None, proto.__closure__)
        fn.__qualname__ = proto.__qualname__
        fn.__doc__ = proto.__doc__
        kern = _EVALUATORS[key] = njit(cache=True, error_model="numpy")(fn)
    return kern


#: A helper called only from compiled code: compiled once, without the wrappers that would
#: make it callable from Python (most of a small function's compile; as ``integrate``'s).
_CALLED = dict(cache=True, error_model="numpy", no_cpython_wrapper=True, no_cfunc_wrapper=True)


@njit(**_CALLED)
def _lu(a, piv):
    """LU with partial pivoting of the square ``a`` in place (L unit lower, U upper); ``piv``
    the row swaps. Small dense blocks: plain loops, no LAPACK call (whose fixed cost per call
    exceeds the arithmetic at these sizes)."""
    k = a.shape[0]
    for c in range(k):
        r = c
        big = abs(a[c, c])
        for i in range(c + 1, k):
            if abs(a[i, c]) > big:
                big = abs(a[i, c])
                r = i
        piv[c] = r
        if r != c:
            for t in range(k):
                tmp = a[c, t]
                a[c, t] = a[r, t]
                a[r, t] = tmp
        d = a[c, c]
        if d == 0.0:
            raise np.linalg.LinAlgError("singular collocation block")
        for i in range(c + 1, k):
            f = a[i, c] / d
            a[i, c] = f
            if f != 0.0:
                for t in range(c + 1, k):
                    a[i, t] -= f * a[c, t]


@njit(**_CALLED)
def _lu_solve(a, piv, b):
    """Solve with the factors of :func:`_lu`, ``b`` (k, r) in place."""
    k = a.shape[0]
    r = b.shape[1]
    for c in range(k):
        p = piv[c]
        if p != c:
            for t in range(r):
                tmp = b[c, t]
                b[c, t] = b[p, t]
                b[p, t] = tmp
    for c in range(k):
        for i in range(c + 1, k):
            f = a[i, c]
            if f != 0.0:
                for t in range(r):
                    b[i, t] -= f * b[c, t]
    for c in range(k - 1, -1, -1):
        d = a[c, c]
        for t in range(r):
            b[c, t] /= d
        for i in range(c):
            f = a[i, c]
            if f != 0.0:
                for t in range(r):
                    b[i, t] -= f * b[c, t]


@njit(cache=True, error_model="numpy")
def condense(A, cT, cq, e):
    """Per-interval condensation (module doc).

    A (N, m n, (m + 1) n) blocks, cT, cq (N, m n) the T and q columns, e = 1 (T) or 2 (T, q).
    Returns ``LU`` (N, m n, m n) and ``piv`` (N, m n), the factors of the blocks
    Ar = A[j][:, n:], ``S`` (N, m n, n) = -Ar^{-1} A0 and ``U`` (N, m n, e) = -Ar^{-1} [cT (, cq)].
    """
    N, mn, w = A.shape
    n = w - mn
    LU = np.empty((N, mn, mn))
    piv = np.empty((N, mn), np.int64)
    S = np.empty((N, mn, n))
    U = np.empty((N, mn, e))
    B = np.empty((mn, n + e))
    for j in range(N):
        for i in range(mn):
            for t in range(mn):
                LU[j, i, t] = A[j, i, n + t]
            for t in range(n):
                B[i, t] = -A[j, i, t]
            B[i, n] = -cT[j, i]
            if e > 1:
                B[i, n + 1] = -cq[j, i]
        _lu(LU[j], piv[j])
        _lu_solve(LU[j], piv[j], B)
        for i in range(mn):
            for t in range(n):
                S[j, i, t] = B[i, t]
            for t in range(e):
                U[j, i, t] = B[i, n + t]
    return LU, piv, S, U


@njit(cache=True, error_model="numpy")
def monodromy(S, n):
    """S'_{N-1} ... S'_0 (n, n), S'_j the last n rows of S[j] (module doc). Plain loops: a
    matrix product would compile numba's BLAS bindings for 4 x 4 matrices, and a slice
    assignment numba's slicing machinery (seconds of compile for four lines)."""
    N, mn, _ = S.shape
    out = np.empty((n, n))
    tmp = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            out[a, b] = 1.0 if a == b else 0.0
    for j in range(N):
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for c in range(n):
                    acc += S[j, mn - n + a, c] * out[c, b]
                tmp[a, b] = acc
        for a in range(n):
            for b in range(n):
                out[a, b] = tmp[a, b]
    return out


@njit(cache=True, error_model="numpy")
def _chain(S, U):
    """The banded elimination of the condensed cyclic system (module doc): the part that
    depends on neither the border rows nor the right-hand side, made once per Jacobian.

    Unknowns x_0 ... x_{N-1} (n each) and z (e); equations x_{j+1} - S'_j x_j - U'_j z = ...
    (x_N = x_0). The chain unknowns x_1 ... x_{N-1} are eliminated in order with partial
    pivoting among the 2 n rows that hold each (what banded LU does), carrying x_0 and z as
    dense border columns. Returns ``prow`` (N - 1, n, 2 n + n + e), the pivot rows of each
    step (columns: current unknown | next | x_0, z), ``mult`` (N - 1, 2 n, n) the multipliers
    and ``perm`` (N - 1, n) the row swaps (to replay on a right-hand side and on the border
    rows: :func:`_chain_solve`), and ``last`` (n, n + e), the rows left on (x_0, z).
    """
    N, mn, n = S.shape
    e = U.shape[2]
    nb = n + e                       # border columns: x_0, z
    wdt = 2 * n + nb                 # panel: current col | next col | border
    # np.empty throughout, zeros written where needed: each of numba's np.zeros signatures
    # is a compile of its own
    prow = np.empty((N - 1, n, wdt))
    mult = np.empty((N - 1, 2 * n, n))
    perm = np.empty((N - 1, n), np.int64)
    carry = np.empty((n, wdt))
    panel = np.empty((2 * n, wdt))
    for a in range(n):
        for t in range(wdt):
            carry[a, t] = 0.0
    cur = 0
    nxt = n
    bc = 2 * n
    # row block 0: x_1 - S'_0 x_0 - U'_0 z; its x_1 entries are the first "current" col
    for a in range(n):
        carry[a, cur + a] = 1.0
        for b in range(n):
            carry[a, bc + b] = -S[0, mn - n + a, b]
        for c in range(e):
            carry[a, bc + n + c] = -U[0, mn - n + a, c]
    for step in range(N - 1):
        # chain unknown x_{step+1}; rows: the carry and row block step + 1
        j = step + 1
        for a in range(n):
            for t in range(wdt):
                panel[a, t] = carry[a, t]
            for t in range(wdt):
                panel[n + a, t] = 0.0
            for b in range(n):
                panel[n + a, cur + b] = -S[j, mn - n + a, b]
            if j < N - 1:
                panel[n + a, nxt + a] = 1.0
            else:
                panel[n + a, bc + a] += 1.0       # x_N = x_0
            for c in range(e):
                panel[n + a, bc + n + c] = -U[j, mn - n + a, c]
        # eliminate the current column with partial pivoting over the 2 n panel rows
        for c in range(n):
            p = c
            big = abs(panel[c, cur + c])
            for i in range(c + 1, 2 * n):
                if abs(panel[i, cur + c]) > big:
                    big = abs(panel[i, cur + c])
                    p = i
            if big == 0.0:
                raise np.linalg.LinAlgError("singular condensed collocation system")
            perm[step, c] = p
            for i in range(c + 1):
                mult[step, i, c] = 0.0
            if p != c:
                for t in range(wdt):
                    tmp = panel[c, t]
                    panel[c, t] = panel[p, t]
                    panel[p, t] = tmp
            d = panel[c, cur + c]
            for i in range(c + 1, 2 * n):
                f = panel[i, cur + c] / d
                mult[step, i, c] = f
                if f != 0.0:
                    for t in range(cur + c, wdt):
                        panel[i, t] -= f * panel[c, t]
        for a in range(n):
            for t in range(wdt):
                prow[step, a, t] = panel[a, t]
        # the n rows left hold the next column (as their current one) and the border
        for a in range(n):
            for t in range(n):
                carry[a, cur + t] = panel[n + a, nxt + t]
                carry[a, nxt + t] = 0.0
            for t in range(nb):
                carry[a, bc + t] = panel[n + a, bc + t]
    last = np.empty((n, nb))
    for a in range(n):
        for t in range(nb):
            last[a, t] = carry[a, bc + t]
    return prow, mult, perm, last


@njit(cache=True, error_model="numpy")
def _chain_solve(prow, mult, perm, last, W, Brow, beta):
    """The condensed cyclic system with its border (module doc), on the elimination of
    :func:`_chain`: its row operations replayed on the right-hand side ``W'_j`` (the last n
    rows of ``W`` (N, m n)), the border rows ``Brow`` (e, N n + e) (on x_0 ... x_{N-1}, z)
    reduced alongside through the pivot rows (right-hand side ``beta`` (e,)), the last
    (n + e) system in (x_0, z) solved with partial pivoting, and the chain by
    back-substitution. Returns (x (N, n), z (e,)).
    """
    N, mn = W.shape
    n = last.shape[0]
    nb = last.shape[1]
    e = nb - n
    cur = 0
    nxt = n
    bc = 2 * n
    prhs = np.empty((N - 1, n))     # right-hand side of the pivot rows of each step
    crhs = np.empty(n)              # of the carried rows
    rp = np.empty(2 * n)
    Bw = np.empty((e, n + nb + 1))  # border rows: current chain col | border | rhs
    Bfull = np.empty(Brow.shape)
    for r in range(e):
        for t in range(Brow.shape[1]):
            Bfull[r, t] = Brow[r, t]
    for a in range(n):
        crhs[a] = W[0, mn - n + a]
    for r in range(e):
        for b in range(n):
            Bw[r, n + b] = Bfull[r, b]            # x_0
        for c in range(e):
            Bw[r, n + n + c] = Bfull[r, N * n + c]  # z
        Bw[r, n + nb] = beta[r]
    for step in range(N - 1):
        j = step + 1
        for a in range(n):
            rp[a] = crhs[a]
            rp[n + a] = W[j, mn - n + a]
        # border rows: their entries on x_{step+1} into the current column
        for r in range(e):
            for b in range(n):
                Bw[r, b] = Bfull[r, j * n + b]
        for c in range(n):
            p = perm[step, c]
            if p != c:
                tmp = rp[c]
                rp[c] = rp[p]
                rp[p] = tmp
            for i in range(c + 1, 2 * n):
                f = mult[step, i, c]
                if f != 0.0:
                    rp[i] -= f * rp[c]
            d = prow[step, c, cur + c]
            for r in range(e):
                f = Bw[r, c] / d
                if f != 0.0:
                    for t in range(c, n):
                        Bw[r, t] -= f * prow[step, c, cur + t]
                    # the border row's next-column entries accumulate into Bfull's next block
                    if j < N - 1:
                        for t in range(n):
                            Bfull[r, (j + 1) * n + t] -= f * prow[step, c, nxt + t]
                    for t in range(nb):
                        Bw[r, n + t] -= f * prow[step, c, bc + t]
                    Bw[r, n + nb] -= f * rp[c]
        for a in range(n):
            prhs[step, a] = rp[a]
            crhs[a] = rp[n + a]
    # the last (n + e) system in the border unknowns (x_0, z)
    G = np.empty((nb, nb))
    g = np.empty(nb)
    for a in range(n):
        for t in range(nb):
            G[a, t] = last[a, t]
        g[a] = crhs[a]
    for r in range(e):
        for t in range(nb):
            G[n + r, t] = Bw[r, n + t]
        g[n + r] = Bw[r, n + nb]
    gp = np.empty(nb, np.int64)
    _lu(G, gp)
    gg = np.empty((nb, 1))
    for t in range(nb):
        gg[t, 0] = g[t]
    _lu_solve(G, gp, gg)
    xb = np.empty(nb)
    for t in range(nb):
        xb[t] = gg[t, 0]
    x = np.empty((N, n))
    for b in range(n):
        x[0, b] = xb[b]
    z = np.empty(e)
    for c in range(e):
        z[c] = xb[n + c]
    # back-substitution: pivot rows of step s: U x_{s+1} + V x_{s+2} + B (x_0, z) = r
    for step in range(N - 2, -1, -1):
        j = step + 1
        v = np.empty(n)
        for a in range(n):
            acc = prhs[step, a]
            if j < N - 1:
                for t in range(n):
                    acc -= prow[step, a, nxt + t] * x[j + 1, t]
            for t in range(nb):
                acc -= prow[step, a, bc + t] * xb[t]
            v[a] = acc
        for a in range(n - 1, -1, -1):
            acc = v[a]
            for t in range(a + 1, n):
                acc -= prow[step, a, cur + t] * x[j, t]
            x[j, a] = acc / prow[step, a, cur + a]
    return x, z


def bordered_solve(LU, piv, S, U, rows, rhs, m, chain=None):
    """Solve the collocation system bordered by ``rows`` (module doc).

    Unknowns (N m n + e,): the node values Y (row-major (N m, n)), then z (e,). ``rows``
    (e, N m n + e) the border rows (the phase row first), ``rhs`` (N m n + e,): the
    collocation rows' right-hand side, then the border rows'. ``chain``: the elimination
    :func:`_chain` of these S, U (made here when None; one per Jacobian serves every solve,
    whatever its border and right-hand side). Returns the solution.

    Kernels called in turn (the interior nodes eliminated from the right-hand side and the
    border, the condensed system, the interior nodes recovered) rather than one: numba links
    a called kernel into its caller and LLVM optimises it again there, which for the banded
    elimination doubled the compile of the whole solve.
    """
    if chain is None:
        chain = _chain(S, U)
    W, Brow, beta = _condensed_border(LU, piv, S, U, rows, rhs, m)
    x, z = _chain_solve(*chain, W, Brow, beta)
    return _expand(S, U, W, x, z, m)


@njit(cache=True, error_model="numpy")
def _condensed_border(LU, piv, S, U, rows, rhs, m):
    """The condensed right-hand side ``W`` (N, m n) = Ar^{-1} b_j and the border ``rows``
    reduced to (x_0 ... x_{N-1}, z): ``Brow`` (e, N n + e), ``beta`` (e,) (see
    :func:`bordered_solve`)."""
    N, mn, n = S.shape
    e = U.shape[2]
    Nm = N * m
    M = Nm * n
    W = np.empty((N, mn))
    b = np.empty((mn, 1))
    for j in range(N):
        for i in range(mn):
            b[i, 0] = rhs[j * mn + i]
        _lu_solve(LU[j], piv[j], b)
        for i in range(mn):
            W[j, i] = b[i, 0]
    # border rows on (x_0 ... x_{N-1}, z), the interior nodes eliminated
    Brow = np.empty((e, N * n + e))
    beta = np.empty(e)
    for r in range(e):
        for t in range(N * n):
            Brow[r, t] = 0.0
        acc = rhs[M + r]
        for c in range(e):
            Brow[r, N * n + c] = rows[r, M + c]
        for j in range(N):
            for a in range(n):
                Brow[r, j * n + a] += rows[r, (j * m) * n + a]
            for i in range(1, m):
                base = (j * m + i) * n
                off = (i - 1) * n
                for a in range(n):
                    cg = rows[r, base + a]
                    if cg == 0.0:
                        continue
                    for t in range(n):
                        Brow[r, j * n + t] += cg * S[j, off + a, t]
                    for c in range(e):
                        Brow[r, N * n + c] += cg * U[j, off + a, c]
                    acc -= cg * W[j, off + a]
        beta[r] = acc
    return W, Brow, beta


@njit(cache=True, error_model="numpy")
def _expand(S, U, W, x, z, m):
    """The full solution (N m n + e,) from the mesh nodes ``x`` (N, n) and ``z`` (e,): the
    interior nodes by the relations of :func:`condense` (see :func:`bordered_solve`)."""
    N, mn, n = S.shape
    e = U.shape[2]
    M = N * m * n
    out = np.empty(M + e)
    for c in range(e):
        out[M + c] = z[c]
    for j in range(N):
        for a in range(n):
            out[(j * m) * n + a] = x[j, a]
        for i in range(1, m):
            off = (i - 1) * n
            for a in range(n):
                v = W[j, off + a]
                for t in range(n):
                    v += S[j, off + a, t] * x[j, t]
                for c in range(e):
                    v += U[j, off + a, c] * z[c]
                out[((j * m) + i) * n + a] = v
    return out


# --------------------------------------------------------------------------- Python side

@njit(cache=True, error_model="numpy")
def _clenshaw(t, coef):
    """sum_i coef[i] T_i(t) for coef (d + 1, k): (k,)."""
    d, k = coef.shape
    out = np.empty(k)
    # per component, plain loops: numba's array expressions cost a second of compile
    for c in range(k):
        b1 = 0.0
        b2 = 0.0
        for i in range(d - 1, 0, -1):
            b0 = 2.0 * t * b1 - b2 + coef[i, c]
            b2 = b1
            b1 = b0
        out[c] = t * b1 - b2 + coef[0, c]
    return out


class ParameterCurve:
    """The right-hand side's parameters p(q) (k,) and dp/dq along the continued parameter.

    Exact values come from the model (``Field.parameters``: one flow per call, about a
    quarter of a millisecond, more than a whole compiled Newton step). On the interval
    ``(lo, hi)`` of a branch they are instead read off a Chebyshev interpolant, accepted only
    when it reproduces the model's values at the midpoints between its nodes to
    ``RTOL`` of each component's size (p is a low-degree polynomial of the detunings for the
    slow flows, so a few nodes reproduce it to rounding); outside that interval, or where no
    degree up to ``MAX_DEGREE`` passes, every call goes to the model, and dp/dq is then a
    central difference (as in :func:`.collocation.jacobian`).
    """

    RTOL = 1e-13
    MAX_DEGREE = 64

    def __init__(self, exact, bounds=None):
        self.exact = exact              # qs (K,) -> (K, k)
        self.cheb = None
        self._last = (None, None)
        if bounds is not None:
            lo, hi = float(min(bounds)), float(max(bounds))
            if hi > lo:
                self._fit(lo, hi)

    def _fit(self, lo, hi):
        C = np.polynomial.chebyshev
        deg = 4
        while deg <= self.MAX_DEGREE:
            t = np.cos(np.pi * (np.arange(deg + 1) + 0.5) / (deg + 1))
            mid = np.cos(np.pi * (np.arange(deg) + 1.0) / (deg + 1))
            pts = 0.5 * (hi + lo) + 0.5 * (hi - lo) * np.concatenate([t, mid])
            try:
                P = np.asarray(self.exact(pts), float)
            except Exception:       # noqa: BLE001 -- any failure: no interpolant, exact calls
                return
            coef = C.chebfit(t, P[:deg + 1], deg)
            err = np.abs(C.chebval(mid, coef).T - P[deg + 1:])
            size = np.max(np.abs(P), axis=0)
            if np.all(err <= self.RTOL * np.maximum(size, 1e-300)):
                self.cheb = (lo, hi, np.ascontiguousarray(coef), np.ascontiguousarray(C.chebder(coef)))
                return
            deg *= 2

    def at(self, q: float):
        """(p (k,), dp/dq (k,)) at q."""
        q = float(q)
        if self._last[0] == q:
            return self._last[1]
        if self.cheb is not None and self.cheb[0] <= q <= self.cheb[1]:
            lo, hi, coef, der = self.cheb
            t = (2.0 * q - hi - lo) / (hi - lo)
            out = (_clenshaw(t, coef), _clenshaw(t, der) * (2.0 / (hi - lo)))
        else:
            dq = 1e-7 * max(1.0, abs(q))
            P = np.asarray(self.exact(np.array([q, q - dq, q + dq])), float)
            out = (np.ascontiguousarray(P[0]), np.ascontiguousarray((P[2] - P[1]) / (2 * dq)))
        self._last = (q, out)
        return out


class Jacobian:
    """The collocation Jacobian at one point, condensed: an operator for ``continuation``.

    ``shape`` (M + 1, M + e) (collocation and phase rows; Y, T (, q) columns);
    :meth:`bordered_solve` solves it bordered by one more row (the continuation's
    pseudo-arclength or tangent row), :meth:`solve` the square case (e = 1); ``scaled(s)`` is
    the same operator with its columns multiplied by s (the continuation's scaled
    coordinates); :meth:`toarray` the dense matrix (only for checks and the rare SVD).
    """

    def __init__(self, system, blocks, phase_row, scale=None, shared=None):
        self.system, self.blocks, self.phase_row = system, blocks, phase_row
        self.scale = scale
        # the condensation, made on the first solve and shared by the scaled copies
        self._shared = shared if shared is not None else {}
        M, e = system.M, system.e
        self.shape = (M + 1, M + e)

    @property
    def cond(self):
        c = self._shared.get("cond")
        if c is None:
            A, cT, cq = self.blocks
            c = self._shared["cond"] = condense(A, cT, cq, self.system.e)
        return c

    def scaled(self, s):
        s = np.asarray(s, float)
        return Jacobian(self.system, self.blocks, self.phase_row,
                        s if self.scale is None else self.scale * s, self._shared)

    @property
    def chain(self):
        """The banded elimination of the condensed system (:func:`_chain`), made on the first
        solve and shared by the scaled copies: every later solve at this Jacobian, whatever its
        border row, replays it (:func:`_chain_solve`)."""
        c = self._shared.get("chain")
        if c is None:
            _, _, S, U = self.cond
            c = self._shared["chain"] = _chain(S, U)
        return c

    def _solve(self, rows, rhs):
        # in y = scale * x the columns are unscaled: the border rows given on x become
        # row / scale, the phase row (a row of J) stays as it is
        LU, piv, S, U = self.cond
        x = bordered_solve(LU, piv, S, U, np.ascontiguousarray(rows), np.ascontiguousarray(rhs, float),
                           self.system.mesh.m, self.chain)
        return x / self.scale if self.scale is not None else x

    def bordered_solve(self, row, rhs):
        """Solve [J; row] x = rhs (row (M + e,) in the operator's coordinates)."""
        if self.system.e != 2:
            raise ValueError("bordered_solve needs the continued system (T and q free)")
        row = np.asarray(row, float)
        rows = np.empty((2, self.phase_row.size))
        rows[0] = self.phase_row
        rows[1] = row / self.scale if self.scale is not None else row
        return self._solve(rows, rhs)

    def solve(self, rhs):
        """Solve J x = rhs for the square system (T free, q fixed)."""
        return self._solve(self.phase_row[None, :], rhs)

    def monodromy(self):
        return monodromy(self.cond[2], self.system.n)

    def toarray(self):
        """The dense (M + 1, M + e) matrix (scaled columns when scaled)."""
        sysm = self.system
        A, cT, cq = self.blocks
        N, mn, w = A.shape
        n, m, M, e = sysm.n, sysm.mesh.m, sysm.M, sysm.e
        out = np.zeros(self.shape)
        idx = sysm.mesh.node_index()
        for j in range(N):
            cols = (idx[j][:, None] * n + np.arange(n)[None, :]).ravel()
            out[j * mn:(j + 1) * mn][:, cols] += A[j]
            out[j * mn:(j + 1) * mn, M] = cT[j]
            if e == 2:
                out[j * mn:(j + 1) * mn, M + 1] = cq[j]
        out[M] = self.phase_row
        if self.scale is not None:
            out *= self.scale[None, :]
        return out


class System:
    """The collocation system of one field on one mesh, compiled (module doc).

    ``with_q``: q is an unknown (continuation, amplitude start: e = 2) or fixed (e = 1).
    :meth:`evaluate` returns ``(R, Jacobian)`` at (Y, T, q); the last evaluation is kept, so
    the residual and the Jacobian at one point cost one kernel call.
    """

    def __init__(self, field, mesh, phase_index: int, n: int, with_q: bool, bounds=None,
                 curve=None):
        self.field, self.mesh, self.phase_index, self.n = field, mesh, int(phase_index), int(n)
        self.e = 2 if with_q else 1
        self.M = mesh.nodes * n
        L, D, _, _ = col._basis(mesh.m)
        self.L, self.D = np.ascontiguousarray(L), np.ascontiguousarray(D)
        self.h = np.ascontiguousarray(mesh.h, float)
        self.kernel = evaluator(field.kernel)
        self.curve = curve if curve is not None else ParameterCurve(field.parameters, bounds)
        N, m = mesh.intervals, mesh.m
        self._key = self._rkey = None
        self._val = self._rval = None
        self._shape = (N, m * n, (m + 1) * n)
        self._dummy = (np.empty((1, 1, 1)), np.empty((1, 1)), np.empty((1, 1)))

    def evaluate(self, Y, T, q):
        """(R, Jacobian) at (Y, T, q); the last point is kept."""
        Y = np.ascontiguousarray(Y, float)
        key = (Y.tobytes(), float(T), float(q))
        if key == self._key:
            return self._val
        R, jac = self._run(Y, T, q, True)
        self._key, self._val = key, (R, jac)
        self._rkey, self._rval = key, R
        return self._val

    def _run(self, Y, T, q, want_jac):
        p, dp = self.curve.at(q)
        if self.e == 1:
            dp = np.zeros_like(dp)
        N, mn, w = self._shape
        R = np.empty(self.M + 1)
        if want_jac:
            A, cT, cq = np.empty(self._shape), np.empty((N, mn)), np.empty((N, mn))
        else:
            A, cT, cq = self._dummy
        ph = np.empty(self.n + 1)
        self.kernel(Y, float(T), p, dp, self.L, self.D, self.h, self.phase_index, want_jac,
                    R, A, cT, cq, ph)
        if not want_jac:
            return R, None
        row = np.zeros(self.M + self.e)
        row[:self.n] = ph[:self.n]
        if self.e == 2:
            row[self.M + 1] = ph[self.n]
        return R, Jacobian(self, (A, cT, cq), row)

    def residual(self, Y, T, q):
        """R at (Y, T, q) alone (no Jacobian: n + 1 times cheaper to evaluate)."""
        Y = np.ascontiguousarray(Y, float)
        key = (Y.tobytes(), float(T), float(q))
        if key == self._rkey:
            return self._rval
        R, _ = self._run(Y, T, q, False)
        self._rkey, self._rval = key, R
        return R

    def jacobian(self, Y, T, q):
        return self.evaluate(Y, T, q)[1]

    def agrees(self, Y, T, q, rtol: float = 1e-8) -> bool:
        """The compiled residual and Jacobian equal the reference ones (numpy field) at (Y, T, q)."""
        f, J = self.field.f, self.field.J
        R0 = col.residual(Y, T, q, f, self.mesh, self.phase_index)
        A0 = col.jacobian(Y, T, q, f, J, self.mesh, self.phase_index, with_q=self.e == 2, dense=True)
        R, jac = self.evaluate(Y, T, q)
        A = jac.toarray()
        if self.e == 2:     # the reference's q column is a central difference: compare loosely
            ok_q = np.allclose(A[:, -1], A0[:, -1], rtol=1e-5, atol=1e-6 * max(np.max(np.abs(A0[:, -1])), 1e-300))
            A, A0 = A[:, :-1], A0[:, :-1]
        else:
            ok_q = True
        tol_r = rtol * max(1.0, float(np.max(np.abs(Y)))) * max(1.0, abs(T))
        return bool(ok_q and np.all(np.isfinite(R)) and np.max(np.abs(R - R0)) <= tol_r
                    and np.max(np.abs(A - A0)) <= rtol * max(1.0, float(np.max(np.abs(A0)))))


#: The line said (once per process, see ``jit.say``) when the compiled system disagrees with
#: the model's own field and the cycles fall back to the numpy reference path.
FALLBACK = ("the compiled periodic-orbit solver disagrees with the model's numpy field at its "
            "check point; cycles use the numpy reference path (same equations, several times "
            "slower)")


#: Per field (weakly, by its ``parameters``): the parameter curve of each range and the
#: verdict of the check of each mesh and phase, so that the branches of one sweep (one field,
#: one range) fit the interpolant and check the kernel once.
_MEMO = weakref.WeakKeyDictionary()


def system(field, mesh, phase_index: int, n: int, with_q: bool, bounds=None, check=None):
    """A compiled :class:`System`, or None where the field has no compiled kernel or the kernel
    disagrees with the field at the check point ``check = (Y, T, q)``; the latter is said on
    stderr (:data:`FALLBACK`, through ``jit.say``: nothing under ``-q``), never silent.
    The check is made once per field, mesh and phase (the first branch's check point)."""
    if getattr(field, "kernel", None) is None or getattr(field, "parameters", None) is None:
        return None
    try:
        memo = _MEMO.setdefault(field.parameters, {})
    except TypeError:       # not weakly referable: nothing kept
        memo = {}
    ckey = ("curve", None if bounds is None else (float(min(bounds)), float(max(bounds))))
    s = System(field, mesh, phase_index, n, with_q, bounds, curve=memo.get(ckey))
    memo[ckey] = s.curve
    if check is not None:
        vkey = ("agrees", mesh.m, np.asarray(mesh.h, float).tobytes(), int(phase_index), int(n),
                bool(with_q))
        ok = memo.get(vkey)
        if ok is None:
            ok = memo[vkey] = s.agrees(*check)
        if not ok:
            say(FALLBACK)
            return None
    return s
