"""Compiled kernels of the alignment bound (imported lazily by :mod:`.bound`).

The same steps as the numpy loops :func:`inertia_cli.ins.bound.covariance_recursion_numpy` and
:func:`inertia_cli.ins.bound.error_budget_numpy` (the oracles: both agree to rounding, about
1e-15 relative, tested), written with explicit loops so that one step costs no interpreter
round trips, and with the transition matrix as a sparse row list: the stationary-platform
model's ``phi`` has about one to three non-zeros per row (the attitude block, the shaping
filters' own poles), so ``phi P phi^T`` costs ``O(nnz ns)`` instead of ``O(ns^3)``.

No ``fastmath``: every sum runs in a fixed order, so the numbers repeat from run to run and
machine to machine with the same numba / LLVM.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def covariance_loop(phi_ptr, phi_col, phi_val, h_ptr, h_col, h_val, qd, r, p, std, gains):  # pragma: no cover - compiled
    """Run the covariance of the optimal filter in place over ``gains.shape[0]`` steps.

    ``phi`` and ``h`` come as CSR rows (``*_ptr`` row starts, ``*_col`` columns, ``*_val``
    values); ``p`` (ns, ns) is the prior on entry and the covariance at t_n on return; ``std``
    (n+1, 3) and ``gains`` (n, rows, ns) are filled.
    """
    ns = p.shape[0]
    n_steps = gains.shape[0]
    rows = h_ptr.shape[0] - 1
    ph = np.empty(ns)
    a = np.empty((ns, ns))
    for c in range(3):
        std[0, c] = math.sqrt(p[c, c])
    for k in range(n_steps):
        for row in range(rows):
            j0, j1 = h_ptr[row], h_ptr[row + 1]
            for i in range(ns):  # ph = P h^T (the columns of P at the row's non-zeros)
                acc = 0.0
                for jj in range(j0, j1):
                    acc += p[i, h_col[jj]] * h_val[jj]
                ph[i] = acc
            s = r[row]
            acc = 0.0
            for jj in range(j0, j1):
                acc += ph[h_col[jj]] * h_val[jj]
            s += acc
            for i in range(ns):
                kk = ph[i] / s
                gains[k, row, i] = kk
                for j in range(ns):
                    p[i, j] -= kk * ph[j]
        for i in range(ns):  # a = phi P
            for j in range(ns):
                a[i, j] = 0.0
            for jj in range(phi_ptr[i], phi_ptr[i + 1]):
                v = phi_val[jj]
                src = phi_col[jj]
                for j in range(ns):
                    a[i, j] += v * p[src, j]
        for i in range(ns):  # p = a phi^T + qd
            for m in range(ns):
                acc = 0.0
                for jj in range(phi_ptr[m], phi_ptr[m + 1]):
                    acc += a[i, phi_col[jj]] * phi_val[jj]
                p[i, m] = acc + qd[i, m]
        for i in range(ns):  # symmetrise
            for j in range(i + 1, ns):
                v = 0.5 * (p[i, j] + p[j, i])
                p[i, j] = v
                p[j, i] = v
        for c in range(3):
            std[k + 1, c] = math.sqrt(max(p[c, c], 0.0))


@njit(cache=True, nogil=True)
def budget_loop(phi_ptr, phi_col, phi_val, h_ptr, h_col, h_val, gains, lmat, acc, c_r):  # pragma: no cover - compiled
    """Backward (adjoint) pass of the error budget, in place.

    ``lmat`` (3, ns) is the identity on the attitude on entry and the map of the initial state
    on return; ``acc`` (3, ns, ns) accumulates ``sum_k outer(L_k[a], L_k[a])``; ``c_r``
    (rows, 3) the squared measurement-noise gains.
    """
    ns = lmat.shape[1]
    n_steps = gains.shape[0]
    rows = h_ptr.shape[0] - 1
    tmp = np.empty((3, ns))
    av = np.empty(3)
    for k in range(n_steps - 1, -1, -1):
        for c in range(3):
            for i in range(ns):
                li = lmat[c, i]
                if li != 0.0:
                    for j in range(ns):
                        acc[c, i, j] += li * lmat[c, j]
        for c in range(3):  # lmat = lmat phi
            for j in range(ns):
                tmp[c, j] = 0.0
            for i in range(ns):
                li = lmat[c, i]
                for jj in range(phi_ptr[i], phi_ptr[i + 1]):
                    tmp[c, phi_col[jj]] += li * phi_val[jj]
            for j in range(ns):
                lmat[c, j] = tmp[c, j]
        for row in range(rows - 1, -1, -1):  # undo the row updates in reverse order
            for c in range(3):
                s = 0.0
                for i in range(ns):
                    s += lmat[c, i] * gains[k, row, i]
                av[c] = s
                c_r[row, c] += s * s
            for jj in range(h_ptr[row], h_ptr[row + 1]):
                col, v = h_col[jj], h_val[jj]
                for c in range(3):
                    lmat[c, col] -= av[c] * v
