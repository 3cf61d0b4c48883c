"""The hand-derived partial velocities of the rigid core equal the autodiff ones (jacfwd/jvp of the kinematics)."""

import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.bodies import rigid
from stariss_jax.sim.case import load_case


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_analytic_rigid_core_equals_autodiff(seed):
    p = load_case("phase1-rigid").params
    rng = np.random.default_rng(seed)
    theta = jnp.asarray(rng.uniform(-3, 3, (2, 2)))
    nu = jnp.asarray(rng.normal(0, 0.3, 10))
    a = rigid.rigid_dynamics(p.station, p.drivers, p.arrays, theta, nu)
    b = rigid.rigid_dynamics_autodiff(p.station, p.drivers, p.arrays, theta, nu)
    for name in ("M", "q_bias", "J_V", "J_Om", "a0_s", "alpha0_b", "p_s", "V_s", "Om_b"):
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        # same quantities by two derivations: agreement to round-off of the largest entry
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * max(1.0, np.abs(y).max()), err_msg=name)
