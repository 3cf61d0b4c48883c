"""NumPy/SciPy reference kernels for the control verification (no JAX import), in the report's notation.

Continuous OCS design of 3.2.1 (lines 337-384): T-2170 Inland torque motor, 6800:1 gear, 77,000 slug ft^2 array,
100-minute orbit, 1 deg steady following error. Equation 1 (with the erratum ``K -> K_B``):
``G(s) = K_th K_M K_G / (s [tau_th tau_M I_A s^3 + I_A (tau_th + tau_M) s^2 + (K_M K_G^2 K_B tau_th + I_A) s
+ K_M K_G^2 K_B])``; Eq 3 ``K_th = K_B K_G theta'/e_ss``; Eq 4 gain ``1/(16.68 T)`` (printed 1/166.8 T).
"""

from __future__ import annotations

import numpy as np
from scipy import signal

OZ_IN = 0.00706155181422  # N m
SLUG_FT2 = 1.3558179483314004  # kg m^2

#: 3.2.1 constants (lines 359-372) in SI
L_M = 3e-3  # H
K_T = 18.9 * OZ_IN  # N m / A
R_T = 3.3  # ohm
K_B = 1.3  # V s/rad
K_M = K_T / R_T  # N m / V   (= 5.727 oz-in/V)
TAU_M = L_M / R_T  # s       (= 0.000909 s)
K_G = 6800.0
I_A = 77000.0 * SLUG_FT2  # kg m^2, line 379
ORBIT_RATE = 2.0 * np.pi / 6000.0  # rad/s, 100-min orbit (line 375)
E_SS = np.pi / 180.0  # rad, 1 deg (line 371)
TAU_TH = 0.01  # s, line 383


def ocs_k_theta(k_b=K_B, k_g=K_G, rate=ORBIT_RATE, e_ss=E_SS):
    """Eq 3 of 3.2.1: ``K_theta = K_B K_G theta' / e_ss`` [V/rad] (= 530.4)."""
    return k_b * k_g * rate / e_ss


def eq4_constant(k_theta, k_b=K_B, k_g=K_G):
    """Eq 4 reduces Eq 1 to ``(1/(c T)) / (s (s + 1/T))`` with ``c = K_G K_B / K_theta`` [s] (= 16.68)."""
    return k_g * k_b / k_theta


def eq1_open_loop(k_theta, tau_th=TAU_TH, tau_m=TAU_M, i_a=I_A, k_m=K_M, k_g=K_G, k_b=K_B):
    """(num, den) polynomial coefficients of Eq 1, highest power first."""
    num = np.array([k_theta * k_m * k_g])
    d = np.array([tau_th * tau_m * i_a, i_a * (tau_th + tau_m), k_m * k_g**2 * k_b * tau_th + i_a,
                  k_m * k_g**2 * k_b])
    return num, np.polymul(d, [1.0, 0.0])


def ocs_following_error_sim(k_theta, t_end=400.0, n=100001, **kw):
    """Steady following error [rad] of the closed Eq 1 loop under a ramp at orbital rate, by scipy lsim."""
    num, den = eq1_open_loop(k_theta, **kw)
    cl_den = np.polyadd(den, num)
    err = signal.lti(den, cl_den)  # E/theta_c = 1/(1+G) = den/(den+num)
    t = np.linspace(0.0, t_end, n)
    _, e, _ = signal.lsim(err, ORBIT_RATE * t, t)
    return float(e[-1])


def closed_loop_poles(k_theta, **kw):
    num, den = eq1_open_loop(k_theta, **kw)
    return np.roots(np.polyadd(den, num))
