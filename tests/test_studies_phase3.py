"""``sensitivity-map`` on a Phase III case (spin rate x wobble-damper gain), at a reduced size, against
individual runs of :func:`stariss_jax.sim.phase3.simulate` that do not go through the study's batch.

The model: phase3-baseline with 2 station modes and 2 array modes, geometric stiffness off (the stiffening's
loads and gradients are tested in tests/test_phase3_loads.py; here the map's machinery is under test), 1-s runs.
The study runs through :func:`stariss_jax.analysis.studies.run_study` (the batch runner, vmapped forward mode).

Independent computation: one jitted ``lax.map`` of UNBATCHED ``phase3.simulate`` runs (each a single run, no
``vmap`` and no forward mode; one compiled program for all of them, to keep the CI cost down), the objectives
written here from their definitions (``phase3.summary`` for the sampled peaks; the log-sum-exp aggregate
``ln(sum exp(beta x)) / beta`` with ``beta = ln(n) / tol`` for the smooth ones), at the two checked grid points
and at their central-difference neighbours in the log coordinates.
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.analysis.studies import run_study
from stariss_jax.paths import data_dir
from stariss_jax.sim import phase3 as p3
from stariss_jax.sim.model import set_path

T_END, CONING_FROM, TOL = 1.0, 0.5, 0.005
REFS = (6000.0, 0.5)  # the study's default normalisations [N m], [deg]
H = 1e-4  # central-difference step in ln(spin), ln(gain)


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    src = (data_dir() / "cases/phase3/phase3-baseline.toml").read_text()
    assert "n_modes = 12 " in src and "n_modes = 10\n" in src
    src = src.replace("n_modes = 12 ", "n_modes = 2 ").replace("n_modes = 10\n", "n_modes = 2\n")
    src = src.replace('"stations/', f'"{data_dir()}/stations/').replace('"structures/', f'"{data_dir()}/structures/')
    src = src.replace("geometric_stiffness = true", "geometric_stiffness = false")
    f = tmp_path_factory.mktemp("p3map") / "reduced.toml"
    f.write_text(src)
    return f


def test_phase3_map_against_individual_runs(reduced, tmp_path):
    out = tmp_path / "map"
    res = run_study("sensitivity-map", case=str(reduced), out=out, quick=True, progress=False,
                    sets=[f"t_end={T_END}", f"coning_from={CONING_FROM}", "n_check=0"])
    assert res["formulation"] == "phase3" and res["checks_passed"]
    assert (out / "sensitivity_map.png").is_file() and (out / "map.csv").is_file()
    assert json.loads((out / "result.json").read_text())["case"] == "phase3-baseline"
    spins = np.array(res["spin_rate_rpm"]) * 2 * np.pi / 60  # (3,) [rad/s]
    gains = np.array(res["gain"])  # (2,)
    smooth = np.stack([res["smooth_peak_root_moment_Nm"], res["smooth_peak_coning_deg"]], axis=-1)
    peak = np.stack([res["peak_root_moment_Nm"], res["peak_coning_deg"]], axis=-1)
    jac = np.array(res["gradient_ln"])  # (n_spin, n_gain, 2, 2): d obj / d (ln spin, ln gain)

    _, params, config, _ = p3.load_phase3_case(reduced)
    se = config.save_every
    config = config.replace(n_steps=int(round(T_END / config.dt)) // se * se)
    ts = np.arange(config.n_steps // se + 1) * config.dt * se
    after = ts >= CONING_FROM - 1e-9
    b_m = np.log(ts.size) / TOL  # one flexible appendage
    b_c = np.log(after.sum()) / TOL

    def one(x):
        p = set_path(set_path(params, "initial.spin_rate", x[0]), "wobble.k_lag", x[1])
        t, _, ch = p3.simulate(p, config)
        s = p3.summary(t, ch, t_acquire=CONING_FROM)
        m = jnp.linalg.norm(ch["fixed_flex_root_moment"][:, 0], axis=-1) / REFS[0]
        c = jnp.degrees(ch["coning_angle"][np.nonzero(after)[0]]) / REFS[1]
        sm = jnp.stack([jax.nn.logsumexp(b_m * m) / b_m * REFS[0], jax.nn.logsumexp(b_c * c) / b_c * REFS[1]])
        return sm, jnp.stack([s["peak_root_moment_Nm"], s["max_coning_angle_deg"]])

    points = [(0, 0), (2, 1)]  # opposite corners of the 3 x 2 grid
    X = []
    for a, b in points:
        for dz in ((0, 0), (H, 0), (-H, 0), (0, H), (0, -H)):
            X.append([spins[a] * np.exp(dz[0]), gains[b] * np.exp(dz[1])])
    sm, pk = jax.device_get(jax.jit(lambda X: jax.lax.map(one, X))(jnp.asarray(X)))
    sm, pk = sm.reshape(len(points), 5, 2), pk.reshape(len(points), 5, 2)
    for i, (a, b) in enumerate(points):
        # the grid values against the individual run at the same point: the same arithmetic batched or not
        # (vmap, forward-mode primal) differs by round-off only; 1e-9 relative leaves room for XLA's reordering
        np.testing.assert_allclose(smooth[a, b], sm[i, 0], rtol=1e-9)
        np.testing.assert_allclose(peak[a, b], pk[i, 0], rtol=1e-9)
        # the smooth peaks bound the sampled peaks from above by at most tol x ref (the LSE bound)
        assert np.all(sm[i, 0] >= pk[i, 0]) and np.all(sm[i, 0] <= pk[i, 0] + TOL * np.array(REFS) + 1e-9)
        fd = np.stack([(sm[i, 1] - sm[i, 2]) / (2 * H), (sm[i, 3] - sm[i, 4]) / (2 * H)], axis=-1)  # (2 obj, 2)
        for m in range(2):
            # smooth in both inputs: central-difference truncation O(H^2 f''') ~ 1e-8 relative; round-off
            # ~1e-16 |f| / H ~ 1e-12 |f|: normwise 1e-6 holds with margin (observed ~1e-9 in the study's report)
            err = np.linalg.norm(jac[a, b, m] - fd[m]) / np.linalg.norm(fd[m])
            assert err <= 1e-6, (a, b, m, jac[a, b, m], fd[m])
        # the gain component alone (much smaller than the spin one for the root moment): 1e-3 of itself plus the
        # round-off of the difference quotient (1e-16 x |f| / H)
        np.testing.assert_allclose(jac[a, b, :, 1], fd[:, 1], rtol=1e-3, atol=1e-11 * np.abs(sm[i, 0]).max())


# ------------------------------------------------------------------------------------------------------------------
# modal-monte-carlo's shared-leaf layout (session 7; here because this session's new tests go in this file): the
# layout that keeps the leaves common to the load cases unbatched (the perturbed arrays built once per draw) gives
# the same sampled peaks as the former layout (every leaf batched over the load cases, the perturbation applied per
# load case), computed in the same test. 2 draws, 1-s runs (40 RK4 steps): the cost is the two compilations.
def test_modal_monte_carlo_shared_layout_equals_per_case_layout():
    from stariss_jax.analysis.design import Aggregation, LoadCaseSettings
    from stariss_jax.analysis.studies.modal_monte_carlo import Settings
    from stariss_jax.analysis.uncertainty import make_modal_uncertainty, sample_uniform

    s = Settings.make(sets=["t_end=1.0", "pointing_from=0.5"])
    _, params, config = s.setup()
    lc = LoadCaseSettings(slew_deg=s.slew_deg, manoeuvre_deg=s.manoeuvre_deg, rcs_burn_s=s.rcs_burn_s)
    kw = dict(bounds=s.bounds(), settings=lc, agg=Aggregation(pointing_from=s.pointing_from))
    new, old = (make_modal_uncertainty(params, config, shared=sh, **kw) for sh in (True, False))
    assert new.axes is not None and old.axes is None
    # only the initial conditions differ between the load cases; the arrays are shared
    assert sum(a == 0 for a in new.axes) <= 3 and new.params.arrays.shapes.ndim == old.params.arrays.shapes.ndim - 1
    U = jnp.asarray(sample_uniform(2, new.d, 11))
    c_new, ok_new = jax.jit(jax.vmap(new.candidates))(U)
    c_old, ok_old = jax.jit(jax.vmap(old.candidates))(U)
    assert bool(np.all(ok_new)) and bool(np.all(ok_old))
    # the same arithmetic batched differently: XLA may reorder sums (1e-16 relative per operation) over 40 steps
    np.testing.assert_allclose(np.asarray(c_new), np.asarray(c_old), rtol=1e-11)
    assert np.max(np.abs(np.asarray(c_new)[0] - np.asarray(c_new)[1]) / np.abs(np.asarray(c_new)[0])) > 1e-6
