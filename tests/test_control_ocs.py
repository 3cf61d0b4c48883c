"""Ball Brothers bang-bang OCS (control/ocs_bangbang.py) and continuous-OCS design numbers (reference)."""

import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import ocs_bangbang as O
from stariss_jax.reference import control_ref as R
from stariss_jax.verify import cases_control as K
from stariss_jax.verify.registry import run_cases


@pytest.mark.parametrize("case", ["ocs-gain", "ocs-bang-bang"])
def test_cases(case):
    bad = [r.as_dict() for r in run_cases([case]) if not r.passed]
    assert not bad, bad


def test_report_constants():
    p = O.OCSBangBangParams()
    assert float(p.coulomb) == pytest.approx(1250.0 * 1.3558179483314004)  # note 1, line 477
    assert R.K_M / R.OZ_IN == pytest.approx(5.727, abs=1e-3)  # line 367
    assert R.TAU_M == pytest.approx(0.000909, abs=1e-6)  # line 369 / errata
    # Eq 3 K_theta = K_B K_G theta'/e_ss: the reference is the report's printed K_theta = 530 (line 377), three
    # significant digits, so it stands for [529.5, 530.5): tolerance 0.5 (our value is 530.4, which the printed
    # number rounds). The exact closed form 1.3 x 6800 x (2 pi/6000)/(pi/180) = 1.3 x 6800 x 0.06 = 530.4 follows
    # from the 3.2.1 inputs by hand (the pi cancels), a check of the arithmetic independent of the report's rounding.
    assert R.ocs_k_theta() == pytest.approx(530.0, abs=0.5)
    assert R.ocs_k_theta() == pytest.approx(1.3 * 6800.0 * 0.06, rel=1e-14)
    assert np.all(R.closed_loop_poles(R.ocs_k_theta()).real < 0)


def test_running_rate_is_the_steady_slip_rate():
    h = K.simulate_ocs_bb(O.OCSBangBangParams(), K.ARRAY_INERTIA, 0.0, 2.0, 1e-3, switch_override=1.0)
    assert h["y"][-1, 1] == pytest.approx(float(O.running_rate(O.OCSBangBangParams())), rel=1e-6)


def test_latch_logic():
    p = O.OCSBangBangParams()
    db = float(p.deadband)
    s = O.ocs_bb_initial_state()

    def upd(s, e, r=0.0):
        return O.ocs_bb_discrete_update(s, p, O.OCSInputs(jnp.asarray(e), jnp.asarray(r), K.ARRAY_INERTIA), 0.01)

    s = upd(s, 0.9 * db)
    assert float(s.u) == 0.0
    s = upd(s, 1.1 * db)
    assert float(s.u) == 1.0
    s = upd(s, 0.3 * db)  # stays on inside the deadband until the null
    assert float(s.u) == 1.0
    s = upd(s, -1e-6)
    assert float(s.u) == 0.0
    s = upd(s, -1.1 * db)
    assert float(s.u) == -1.0


def test_smooth_relay_converges_to_exact_hysteresis_free_relay():
    """The smooth OCS switch converges to the exact relay with the threshold at deadband/2 (the hysteresis-free
    form, see module doc) away from the switching points."""
    from stariss_jax.control import smooth as sm

    p = O.OCSBangBangParams()
    e = jnp.linspace(-0.2, 0.2, 4001)
    far = np.abs(np.abs(np.asarray(e)) - 0.5 * float(p.deadband)) > 0.005
    errs = [np.max(np.abs(np.where(far, sm.relay(e, 0.5 * p.deadband, smooth=True, sharpness=k)
                                   - sm.relay(e, 0.5 * p.deadband), 0.0))) for k in (1e2, 1e3, 1e4)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-12
