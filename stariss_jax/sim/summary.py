"""Scalar summaries of a run (differentiable: any of them can be a study objective)."""

from __future__ import annotations

import jax.numpy as jnp

DEG = 180.0 / jnp.pi

#: Scalar summary keys usable as ``--objective`` (lists such as ``peak_root_force_N`` are not scalar).
SCALAR_KEYS = (
    "max_pointing_error_deg",
    "rms_pointing_error_deg",
    "max_rate_error_deg_s",
    "max_pointing_error_after_acquisition_deg",
    "max_rate_error_after_acquisition_deg_s",
    "max_root_moment_Nm",
    "rms_root_moment_Nm",
    "max_root_force_N",
    "max_array_error_deg",
    "angular_momentum_drift_rel",
    "energy_drift_rel",
)


def _norm(x):
    # smooth at zero so that gradients of RMS/peaks stay finite when a channel is identically zero
    return jnp.sqrt(jnp.sum(x * x, axis=-1) + 1e-300)


def summarize(ts, ch: dict, t_acquire: float = 0.0) -> dict:
    """Summary values from the saved channels.

    Args:
        ts: save times (N,) [s]; ch: channels as produced by :func:`stariss_jax.sim.dynamics.diagnostics`
            stacked over time; t_acquire: start of the "after acquisition" window [s].

    Returns:
        dict of scalars (and per-array lists ``peak_root_force_N``, ``peak_root_moment_Nm``). Pointing error is the
        magnitude of the attitude-error vector; rate error is the magnitude of the station rate relative to the
        commanded frame. Drifts are ``max_t |X(t) - X(0)| / |X(0)|`` (momentum: vector norm).
    """
    pe = _norm(ch["attitude_error"]) * DEG
    re = _norm(ch["rate_error"]) * DEG
    after = ts >= t_acquire
    rm = _norm(ch["root_moment"])  # (N, 2)
    rf = _norm(ch["root_force"])
    H = ch["angular_momentum"]
    E = ch["energy"]
    H0 = jnp.linalg.norm(H[0])
    out = {
        "max_pointing_error_deg": jnp.max(pe),
        "rms_pointing_error_deg": jnp.sqrt(jnp.mean(pe**2)),
        "max_rate_error_deg_s": jnp.max(re),
        "max_pointing_error_after_acquisition_deg": jnp.max(jnp.where(after, pe, 0.0)),
        "max_rate_error_after_acquisition_deg_s": jnp.max(jnp.where(after, re, 0.0)),
        "peak_root_force_N": jnp.max(rf, axis=0),
        "peak_root_moment_Nm": jnp.max(rm, axis=0),
        "max_root_moment_Nm": jnp.max(rm),
        "rms_root_moment_Nm": jnp.sqrt(jnp.mean(rm**2)),
        "max_root_force_N": jnp.max(rf),
        "max_array_error_deg": jnp.max(jnp.abs(ch["array_error"])) * DEG,
        "angular_momentum_drift_rel": jnp.max(jnp.linalg.norm(H - H[0][None, :], axis=-1)) / jnp.maximum(H0, 1e-300),
        "energy_drift_rel": jnp.max(jnp.abs(E - E[0])) / jnp.maximum(jnp.abs(E[0]), 1e-300),
    }
    # full actuators (present only when the case uses them)
    if "propellant" in ch:
        out["propellant_kg"] = ch["propellant"][-1] - ch["propellant"][0]
        out["jet_impulse_Ns"] = ch["jet_impulse"][-1] - ch["jet_impulse"][0]
    if "cmg_saturation" in ch:
        out["max_cmg_saturation"] = jnp.max(ch["cmg_saturation"])
    return out
