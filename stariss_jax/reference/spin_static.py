"""NumPy reference: the linear static solve of a cantilevered structure spinning about a fixed axis, and its root
load (issue 12, "steady-spin root loads of a flexible appendage against an FE static solve"). Never imports JAX.

Report 4.3.1 Eq 2 (with the beam-column term B the report neglects, line 4714): ``A u = f_c`` with ``A = K_e + K_c
(+ B)`` the caller's full-DOF (6n, 6n) stiffness, ``f_c = -m_k W W (x_k - p)`` the centrifugal loads of the lumped
node masses (translations only), ``p`` a point of the spin axis. The root reaction (carrier -> structure) is the
resultant of the nodal inertial loads on the DEFLECTED points, ``F = sum m_k W W (x_k + u_k - p)`` and ``M = sum
(x_k + u_k) x m_k W W (x_k + u_k - p)`` about the structure origin (the root).
"""

from __future__ import annotations

import numpy as np


def centrifugal_static_root_load(A, m, X, p, WW, free=None, T=None):
    """``(F (3,) [N], M (3,) [N m], u (6n,))`` of the module docstring.

    Args:
        A: (6n, 6n) full-DOF stiffness; m: (n,) [kg] lumped node masses; X: (n, 3) [m] node positions; p: (3,)
            [m] a point of the spin axis; WW: (3, 3) ``W W`` of the angular velocity [1/s^2].
        free: free DOF indices (the solve over them, the others zero), or
        T: (6n, r) a reduced basis ``u = T q`` (Galerkin solve ``T^T A T q = T^T f``); exactly one of the two.
    """
    A, m, X, p, WW = (np.asarray(a, dtype=float) for a in (A, m, X, p, WW))
    n = X.shape[0]
    f = np.zeros((n, 6))
    f[:, :3] = -m[:, None] * ((X - p) @ WW.T)
    if (free is None) == (T is None):
        raise ValueError("centrifugal_static_root_load: give exactly one of 'free' and 'T'")
    if T is not None:
        T = np.asarray(T, dtype=float)
        u = T @ np.linalg.solve(T.T @ A @ T, T.T @ f.reshape(-1))
    else:
        free = np.asarray(free, dtype=int)
        u = np.zeros(6 * n)
        u[free] = np.linalg.solve(A[np.ix_(free, free)], f.reshape(-1)[free])
    x = X + u.reshape(-1, 6)[:, :3]
    load = m[:, None] * ((x - p) @ WW.T)  # m_k a_k (centripetal)
    return load.sum(0), np.cross(x, load).sum(0), u
