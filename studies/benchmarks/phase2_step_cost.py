"""Indicative cost per RK4 step of phase2-baseline against phase1-baseline in the same process (docs/phase2.md,
Speed): 10 s of each, channels every 20 steps, best of 5 interleaved repeats. Shared machines: relative only."""
import time

import jax
jax.config.update("jax_enable_x64", True)
from stariss_jax.sim import phase2
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate
T = 10.0
c1 = load_case("phase1-baseline")
cfg1 = c1.config.replace(t_end=T)
name, P, C, _ = phase2.load_phase2_case("phase2-baseline")
C = phase2.Phase2Config(**{**C.__dict__, "base": C.base.replace(t_end=T)})
n = cfg1.n_steps
f1 = jax.jit(lambda p: simulate(p, cfg1).states.w_s)
f2 = jax.jit(lambda p: phase2.simulate(p, C)[1].base.w_s)
for f, p in ((f1, c1.params), (f2, P)):
    jax.block_until_ready(f(p))
best = {"phase1-baseline": 1e9, "phase2-baseline": 1e9}
for _ in range(5):
    for f, p, lab in ((f1, c1.params, "phase1-baseline"), (f2, P, "phase2-baseline")):
        t0 = time.time(); jax.block_until_ready(f(p)); best[lab] = min(best[lab], time.time() - t0)
for lab, b in best.items():
    print(f"{lab}: best of 5 (interleaved) {b / n * 1e6:.0f} us/step")
print("ratio", best["phase2-baseline"] / best["phase1-baseline"])
