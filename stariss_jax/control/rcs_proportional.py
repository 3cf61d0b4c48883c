"""Perfect proportional reaction control (4.1.5.3.2, line 1890).

``T = diag(I0) (K_theta phi_eps - K_theta_dot omega_eps)``. The report prints ``+ K_theta_dot w`` with the
raw body rate; we use the rate error relative to the commanded (RTN-fixed) frame and a positive rate gain, so
that earth pointing at orbital rate has no steady hang-off (see docs/model.md).
"""

from __future__ import annotations

from stariss_jax.control.simple_cmg import AcsParams


def rcs_proportional(phi_eps, rate_err, inertia_diag, p: AcsParams):
    """Torque on the station (3,) [N m] from attitude error (3,) [rad] and rate error (3,) [rad/s]."""
    return inertia_diag * (p.k_attitude * phi_eps - p.k_rate * rate_err)
