"""Small matrix products as fusible elementwise work (a jaxpr rewrite for XLA's CPU backend).

On the CPU, XLA runs a compiled function as a sequence of kernels, each with a fixed dispatch cost of roughly
0.1 us. It fuses elementwise operations and reductions into shared loop kernels, but every ``dot_general`` (a
matrix product, ``@``, ``einsum``) stays a kernel of its own. The vector field of the simulation is made of many
3 x 3, 6 x 6 and 10 x 10 products: in ``phase1-baseline`` 30 of its 160 kernels were such dots, each costing more
to dispatch than to compute.

:func:`small_dots_fused` traces a function to a jaxpr and evaluates it again with every ``dot_general`` whose
operands are small written as a broadcast multiply followed by a sum over the contracted axes. XLA then fuses that
work with its neighbours. The result is the same product (the summation order differs, so it agrees to a few
units of round-off); derivatives, ``vmap`` and ``jit`` see only standard primitives. Products with more than
``max_elements`` elements in their broadcast intermediate, and everything inside control flow (``scan``,
``cond``, ``while``) and custom-derivative rules, are left as they are.

Set ``STARISS_FUSE_SMALL_DOTS=0`` in the environment to switch the rewrite off (for benchmarks and checks).
"""

from __future__ import annotations

import math
import os
import string

import jax
import jax.numpy as jnp
from jax.extend import core as jcore

#: default bound on the elements of the broadcast product (beyond it a library matmul is faster)
MAX_ELEMENTS = 4096


def enabled() -> bool:
    """True unless ``STARISS_FUSE_SMALL_DOTS`` is set to ``0`` (read when a function is traced)."""
    return os.environ.get("STARISS_FUSE_SMALL_DOTS", "1") != "0"


def _dot_as_multiply_sum(lhs, rhs, dimension_numbers):
    """``lax.dot_general(lhs, rhs, dimension_numbers)`` as one broadcast product and one sum (same output layout:
    batch axes, then the free axes of ``lhs``, then those of ``rhs``)."""
    (lc, rc), (lb, rb) = dimension_numbers
    letters = iter(string.ascii_letters)
    lab_l, lab_r = [None] * lhs.ndim, [None] * rhs.ndim
    for a, b in zip(lb, rb):
        lab_l[a] = lab_r[b] = next(letters)
    for a, b in zip(lc, rc):
        lab_l[a] = lab_r[b] = next(letters)
    for i in range(lhs.ndim):
        lab_l[i] = lab_l[i] or next(letters)
    for i in range(rhs.ndim):
        lab_r[i] = lab_r[i] or next(letters)
    batch = [lab_l[a] for a in lb]
    free_l = [c for i, c in enumerate(lab_l) if i not in lb and i not in lc]
    free_r = [c for i, c in enumerate(lab_r) if i not in rb and i not in rc]
    contracted = [lab_l[a] for a in lc]
    order = batch + free_l + free_r + contracted

    def expand(x, labels):
        present = [c for c in order if c in labels]
        x = jnp.transpose(x, [labels.index(c) for c in present])
        return x[tuple(slice(None) if c in labels else None for c in order)]

    prod = expand(lhs, lab_l) * expand(rhs, lab_r)
    n = len(contracted)
    return prod.sum(axis=tuple(range(prod.ndim - n, prod.ndim))) if n else prod


def _small(eqn, max_elements) -> bool:
    """True for a floating-point ``dot_general`` whose broadcast product has at most ``max_elements`` elements."""
    lhs, rhs = (v.aval for v in eqn.invars)
    (_, rc), (_, rb) = eqn.params["dimension_numbers"]
    if not (jnp.issubdtype(lhs.dtype, jnp.floating) and lhs.dtype == rhs.dtype):
        return False
    free_r = math.prod(d for i, d in enumerate(rhs.shape) if i not in rb and i not in rc)
    return math.prod(lhs.shape) * free_r <= max_elements


def _eval(jaxpr, consts, args, max_elements):
    env = {}

    def read(v):
        return v.val if isinstance(v, jcore.Literal) else env[v]

    for v, x in zip(jaxpr.constvars, consts):
        env[v] = x
    for v, x in zip(jaxpr.invars, args):
        env[v] = x
    for eqn in jaxpr.eqns:
        invals = [read(v) for v in eqn.invars]
        name = eqn.primitive.name
        if name == "dot_general" and _small(eqn, max_elements):
            out = _dot_as_multiply_sum(*invals, eqn.params["dimension_numbers"])
            outs = [out.astype(eqn.outvars[0].aval.dtype)]
        elif name in ("pjit", "jit") and "jaxpr" in eqn.params:
            inner = eqn.params["jaxpr"]
            outs = _eval(inner.jaxpr, inner.consts, invals, max_elements)
        else:
            with eqn.ctx.manager:
                outs = eqn.primitive.bind(*invals, **eqn.primitive.get_bind_params(eqn.params))
            if not eqn.primitive.multiple_results:
                outs = [outs]
        for v, x in zip(eqn.outvars, outs):
            env[v] = x
    return [read(v) for v in jaxpr.outvars]


def small_dots_fused(fn, max_elements: int | None = None):
    """``fn`` (positional pytree arguments, pytree result) with its small matrix products rewritten as fusible
    multiply-sums (see the module docstring); ``max_elements`` defaults to :data:`MAX_ELEMENTS` (read when ``fn``
    is wrapped). Returns ``fn`` itself when the rewrite is switched off."""
    if not enabled():
        return fn
    if max_elements is None:
        max_elements = MAX_ELEMENTS

    def wrapped(*args):
        closed, out_shape = jax.make_jaxpr(fn, return_shape=True)(*args)
        flat = jax.tree_util.tree_leaves(args)
        outs = _eval(closed.jaxpr, closed.consts, flat, max_elements)
        return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(out_shape), outs)

    return wrapped
