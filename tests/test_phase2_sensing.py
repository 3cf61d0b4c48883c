"""The sensed attitude and rate of Phase II use the exact node rotation (the 1-2-3 sequence the mechanics uses),
checked against finite-rotation closed forms of the report's cross-product law (4.1.5.3.1).

Setup: ``phase2-baseline`` with the station at the commanded attitude and rate (``initial.attitude`` = the
guidance angles, no rate offset), and the sensor node's rotation rows of the first three modes set to the
identity, so that the node's elastic rotation is ``theta = eta_s[0:3]`` (and ``theta' = eta_s'[0:3]``). The
mechanics is not looked at (the shapes are no longer orthogonal), only the sensed channels at t = 0.

Closed forms (derived in the docstring of :func:`test_sensed_attitude_is_the_exact_node_rotation`): a node turned
by a finite angle ``a`` about one station axis relative to the commanded frame reads the error ``-sin(a)`` on that
axis and 0 on the others (the first-order form read ``-a``); its rate relative to the station is
``W(theta) theta'`` in node axes: ``theta' = (a', 0, 0)`` at ``theta = (0, b, 0)`` reads ``a' (cos b, 0, sin b)``.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.sim import phase2


def _setup():
    _, P, C, _ = phase2.load_phase2_case("phase2-baseline")
    g = P.base.guidance
    P = eqx.tree_at(lambda x: (x.base.initial.attitude, x.base.initial.rate_offset), P,
                    (jnp.stack([g.alpha_c, g.beta_c, g.gamma_c]), jnp.zeros(3)))
    s = C.sensor_node
    shapes = P.station.shapes.at[s, 3:6, :].set(0.0).at[s, 3:6, 0:3].set(jnp.eye(3))
    P = eqx.tree_at(lambda x: x.station.shapes, P, shapes)
    return P, C


def test_sensed_attitude_is_the_exact_node_rotation():
    """Node rotations of 0.3 rad about each station axis in turn (and one small one, 1e-4 rad): sensed error
    ``-sin(0.3)`` on that axis, 0 elsewhere, to 1e-12 (round-off of the DCM products; the first-order form
    would be off by ``0.3 - sin 0.3 = 4.4e-3``). Derivation for the x axis: the node's rows are ``C1(a) C_si``,
    so its pitch axis is ``P_n = cos(a) P + sin(a) Y`` with the commanded ``P_c = P``;
    ``E2 = P_n x P_c = -sin(a) R``, resolved in node axes ``-sin(a) e_x``: roll ``-sin a``; ``E1 = R_n x R_c = 0``.
    The y and z axes follow the same way (pitch from ``E1``, yaw from ``E2``).

    Rates: ``theta = (0, b, 0)`` with ``theta' = (a', 0, 0)``: the first rotation's axis seen from the node frame
    after the second is ``C2(b) e_x = (cos b, 0, sin b)``; and ``theta = (a, 0, 0)`` with ``theta' = (0, b', 0)``
    reads ``(0, b', 0)`` (the second axis is the node's y axis when the third angle is 0). Tolerance 1e-12."""
    P, C = _setup()
    y0 = phase2.initial_state(P, C)
    N = y0.eta_s.shape[0]
    a = 0.3
    cases = np.zeros((5, 2, N))
    cases[0, 0, 0] = a
    cases[1, 0, 1] = a
    cases[2, 0, 2] = a
    cases[3, 0, 1], cases[3, 1, 0] = a, 0.02  # theta = (0, a, 0), theta' = (0.02, 0, 0)
    cases[4, 0, 0], cases[4, 1, 1] = 1e-4, 0.03  # theta = (1e-4, 0, 0), theta' = (0, 0.03, 0)

    def sensed(ed):
        y = eqx.tree_at(lambda s: (s.eta_s, s.eta_s_dot), y0, (ed[0], ed[1]))
        ch = phase2.diagnostics(0.0, y, P, C)
        return ch["sensed_attitude_error"], ch["sensed_rate_error"], ch["attitude_error"], ch["rate_error"]

    phi, rate, phi0, rate0 = (np.asarray(v) for v in jax.jit(jax.vmap(sensed))(jnp.asarray(cases)))
    # the station itself is at the commanded attitude and rate
    assert np.max(np.abs(phi0)) < 1e-12 and np.max(np.abs(rate0)) < 1e-12
    for k in range(3):
        want = np.zeros(3)
        want[k] = -np.sin(a)
        np.testing.assert_allclose(phi[k], want, atol=1e-12)
        np.testing.assert_allclose(rate[k], 0.0, atol=1e-12)
    np.testing.assert_allclose(phi[4], [-np.sin(1e-4), 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(rate[3], 0.02 * np.array([np.cos(a), 0.0, np.sin(a)]), atol=1e-12)
    np.testing.assert_allclose(rate[4], [0.0, 0.03, 0.0], atol=1e-12)
    assert abs(phi[0][0] + a) > 4e-3  # not the first-order form
