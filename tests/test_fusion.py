"""The small-dot rewrite (stariss_jax/fusion.py): same products as NumPy, same derivatives, works under vmap and
jit, and leaves large products and control flow alone. Tolerance 1e-14 relative: the rewrite sums the same
products in another order (a few ulps)."""

from __future__ import annotations

import re

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.fusion import small_dots_fused


def _f(a, b, c):
    # matrix-vector, batched matrix-matrix, einsum with two contractions, a product inside a jitted helper
    y = a @ b[0]
    z = jnp.einsum("kij,kjl->kil", b, b)
    w = jnp.einsum("ij,kjl,l->ki", a, b, c)
    v = jax.jit(lambda m: m.T @ m)(a)
    return {"y": y, "z": z, "w": w, "v": v, "s": jnp.sum(z) * c}


def _args(seed=0):
    rng = np.random.default_rng(seed)
    return (jnp.asarray(rng.normal(size=(3, 3))), jnp.asarray(rng.normal(size=(4, 3, 3))),
            jnp.asarray(rng.normal(size=3)))


def test_values_match_numpy():
    a, b, c = _args()
    out = jax.jit(small_dots_fused(_f))(a, b, c)
    A, B, Cv = (np.asarray(x) for x in (a, b, c))
    ref = {"y": A @ B[0], "z": np.einsum("kij,kjl->kil", B, B), "w": np.einsum("ij,kjl,l->ki", A, B, Cv),
           "v": A.T @ A}
    ref["s"] = ref["z"].sum() * Cv
    for k, r in ref.items():
        np.testing.assert_allclose(np.asarray(out[k]), r, rtol=1e-14, atol=1e-14 * np.abs(r).max(), err_msg=k)


def test_derivatives_and_vmap_match_the_plain_function():
    a, b, c = _args(1)

    def loss(fn):
        return lambda a, b, c: sum(jnp.sum(jnp.sin(v)) for v in jax.tree_util.tree_leaves(fn(a, b, c)))

    g_ref = jax.grad(loss(_f), argnums=(0, 1, 2))(a, b, c)
    g_new = jax.jit(jax.grad(loss(small_dots_fused(_f)), argnums=(0, 1, 2)))(a, b, c)
    for x, y in zip(g_ref, g_new):
        np.testing.assert_allclose(np.asarray(y), np.asarray(x), rtol=1e-13, atol=1e-13 * float(jnp.abs(x).max()))
    batch = jnp.stack([a, 2 * a, -a])
    v_ref = jax.vmap(_f, in_axes=(0, None, None))(batch, b, c)
    v_new = jax.jit(jax.vmap(small_dots_fused(_f), in_axes=(0, None, None)))(batch, b, c)
    for k in v_ref:
        np.testing.assert_allclose(np.asarray(v_new[k]), np.asarray(v_ref[k]), rtol=1e-14,
                                   atol=1e-14 * float(jnp.abs(v_ref[k]).max()), err_msg=k)


def test_no_small_dot_is_left_and_large_ones_stay():
    a, b, c = _args()
    hlo = jax.jit(small_dots_fused(_f)).lower(a, b, c).compile().as_text()
    assert re.search(r"\bdot\(", hlo) is None
    big = jnp.ones((200, 200))
    hlo = jax.jit(small_dots_fused(lambda m: m @ m)).lower(big).compile().as_text()
    assert re.search(r"\bdot\(", hlo) is not None


def test_switch_off(monkeypatch):
    monkeypatch.setenv("STARISS_FUSE_SMALL_DOTS", "0")
    assert small_dots_fused(_f) is _f
