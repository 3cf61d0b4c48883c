"""Gradients through the smooth forms against central differences (issue 5).

The CMG case uses one compiled jvp for both the derivative and the central differences (its primal output), which
keeps the test fast on a shared CPU; the OCS case uses reverse mode.
"""

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.verify import cases_control as K


def test_grad_rms_pointing_wrt_cmg_gains():
    """d RMS(phi) / d(scale of K_D) and d/d(scale of K_R) of the CMG-held station (acs.k_attitude, acs.k_rate)."""
    obj = lambda ab: K.cmg_rms_pointing(ab[0], ab[1], t_end=3.0)  # noqa: E731
    value_and_jvp = jax.jit(lambda x, v: jax.jvp(obj, (x,), (v,)))
    x0 = jnp.array([1.0, 1.0])
    h = 1e-4
    for e in np.eye(2):
        _, g = value_and_jvp(x0, jnp.asarray(e))
        fd = (float(value_and_jvp(x0 + h * e, jnp.asarray(e))[0])
              - float(value_and_jvp(x0 - h * e, jnp.asarray(e))[0])) / (2 * h)
        assert abs(float(g)) > 1e-8
        assert np.isclose(float(g), fd, rtol=1e-5), (g, fd)


def test_grad_rms_drive_error_wrt_ocs_time_constant():
    """d RMS(drive error) / d tau_gen of the smooth bang-bang OCS."""
    f = jax.jit(lambda t: K.ocs_rms_error(t, t_end=30.0))
    g = float(jax.jit(jax.grad(lambda t: K.ocs_rms_error(t, t_end=30.0)))(0.05))
    fd = (float(f(0.05 + 1e-5)) - float(f(0.05 - 1e-5))) / 2e-5
    assert abs(g) > 0
    assert np.isclose(g, fd, rtol=1e-4), (g, fd)
