"""The simulation's three pytrees: ``Params`` (tunable float leaves), ``State`` (integrated), ``Config`` (static).

Every leaf of ``Params`` is a float64 array in SI units, so any of them can be swept with ``vmap`` or
differentiated with ``grad``; parameter paths such as ``acs.k_attitude`` name attributes
(:func:`get_path` / :func:`set_path`). ``Config`` holds counts, flags and the solver choice and is static under
``jit``.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.bodies.flexible import FlexArrayParams
from stariss_jax.bodies.rigid import DriverParams, RigidArrayParams, StationParams
from stariss_jax.control.cmg3pm import CMG3PMParams
from stariss_jax.control.jets import JetsParams
from stariss_jax.control.ocs_bangbang import OCSBangBangParams
from stariss_jax.control.ocs_continuous import OcsParams
from stariss_jax.control.simple_cmg import AcsParams
from stariss_jax.control.wobble import WobbleParams
from stariss_jax.multibody.fixed import FixedAppendageParams, no_fixed_appendages
from stariss_jax.params_spec import param


class OrbitParams(eqx.Module):
    """Reference orbit at epoch (mean elements for the Brouwer-Lyddane model, 4.1.6).

    Attributes:
        altitude: semi-major axis minus the Earth's equatorial radius (EGM96) [m].
        eccentricity: mean eccentricity [-] (the circular model ignores it).
        inclination, raan: [rad].
        arg_perigee: mean argument of perigee [rad] (the circular model ignores it).
        u0: mean argument of latitude at epoch, argp + M0 [rad].
    """

    altitude: jax.Array = param("m", (), "semi-major axis minus the Earth's equatorial radius (EGM96)", positive=True)
    eccentricity: jax.Array = param("1", (), "mean eccentricity (the circular model ignores it)",
                                    interval=(0.0, 1.0))
    inclination: jax.Array = param("rad", (), "mean inclination")
    raan: jax.Array = param("rad", (), "mean right ascension of the ascending node")
    arg_perigee: jax.Array = param("rad", (), "mean argument of perigee (the circular model ignores it)")
    u0: jax.Array = param("rad", (), "mean argument of latitude at epoch, argp + M0")


class SunParams(eqx.Module):
    """Sun direction angles of 4.1.5.2: gamma (ecliptic longitude) and delta (obliquity) [rad]."""

    gamma: jax.Array = param("rad", (), "sun ecliptic longitude (4.1.5.2)")
    delta: jax.Array = param("rad", (), "obliquity of the ecliptic (4.1.5.2)")


class GuidanceParams(eqx.Module):
    """Commanded Euler angles relative to RTN (4.1.1.3) [rad]; default earth pointing (-90 deg, 0, 0)."""

    alpha_c: jax.Array = param("rad", (), "commanded Euler angle alpha relative to RTN (4.1.1.3)")
    beta_c: jax.Array = param("rad", (), "commanded Euler angle beta relative to RTN (4.1.1.3)")
    gamma_c: jax.Array = param("rad", (), "commanded Euler angle gamma relative to RTN (4.1.1.3)")


class InitialParams(eqx.Module):
    """Initial conditions.

    Attributes:
        attitude: station Euler angles (alpha, beta, gamma) relative to RTN at t = 0 (3,) [rad].
        rate_offset: station angular velocity relative to the RTN frame, station axes (3,) [rad/s].
        driver_angles: (phi_J, psi_J) (2, 2) [rad] (ignored when ``Config.drivers_start_on_sun``).
        driver_rates: array-side rates (phi_J', psi_J') (2, 2) [rad/s].
    """

    attitude: jax.Array = param("rad", (3,), "station Euler angles (alpha, beta, gamma) relative to RTN at t = 0")
    rate_offset: jax.Array = param("rad/s", (3,), "station angular velocity relative to RTN at t = 0, station axes")
    driver_angles: jax.Array = param("rad", (2, 2), "driver angles (phi_J, psi_J) at t = 0 (ignored when "
                                     "config.drivers_start_on_sun)")
    driver_rates: jax.Array = param("rad/s", (2, 2), "array-side driver rates (phi_J', psi_J') at t = 0")


class Params(eqx.Module):
    """All tunable quantities of a case (SI units). See ``stariss-jax params CASE`` for every path.

    ``arrays`` is a :class:`RigidArrayParams` for ``Config.array_model = "rigid"`` and a
    :class:`~stariss_jax.bodies.flexible.FlexArrayParams` (mass points + cantilever modes) otherwise.
    """

    station: StationParams
    drivers: DriverParams
    arrays: RigidArrayParams | FlexArrayParams
    acs: AcsParams
    ocs: OcsParams
    orbit: OrbitParams
    sun: SunParams
    guidance: GuidanceParams
    initial: InitialParams
    # full actuators (issue 5; optional case sections, defaults in stariss_jax.sim.actuators)
    cmg3pm: CMG3PMParams
    rcs16: JetsParams
    rcs6: JetsParams
    wobble: WobbleParams
    ocs_bb: OCSBangBangParams
    # rigid appendages fixed on the station (optional case section [fixed]; none in the report's Phase I cases)
    fixed: FixedAppendageParams = eqx.field(default_factory=no_fixed_appendages)


class State(eqx.Module):
    """Integrated state.

    Attributes:
        r_i: displacement of the station reference point from its unperturbed orbital position, ECI [m] (3,).
        q_is: station attitude quaternion (scalar first), station -> ECI (4,).
        v_s: inertial velocity of the reference point relative to the orbiting origin, station axes [m/s] (3,).
        w_s: station angular velocity, station axes [rad/s] (3,).
        theta: driver angles (phi_J, psi_J) [rad] (2, 2); phi_J is the array-side roll-parallel angle.
        u: driver axis rates (phi_J', psi_J'), array side [rad/s] (2, 2).
        eta, eta_dot: cantilever modal coordinates of the arrays and their rates (2, N) (N = 0 for rigid arrays).
        syn, syn_dot: synthetic-mode coordinates and rates (2, 6) for ``array_model = "synthetic"``, else (2, 0).
        act: the states of the selected actuators, by actuator name (dict; see :mod:`stariss_jax.sim.actuators`):
            e.g. ``"simple_cmg"`` the lagged attitude error (3,) [rad], ``"ocs_continuous"`` the OCS filter states
            (:class:`~stariss_jax.sim.actuators.ocs_continuous.OCSFilterState`), ``"cmg3pm"`` the CMG gimbals.
            Actuators that are not selected have no entry.
    """

    r_i: jax.Array
    q_is: jax.Array
    v_s: jax.Array
    w_s: jax.Array
    theta: jax.Array
    u: jax.Array
    eta: jax.Array
    eta_dot: jax.Array
    syn: jax.Array
    syn_dot: jax.Array
    act: dict


Controller = Literal["simple_cmg", "rcs_proportional", "cmg3pm", "jets16", "jets6", "none"]
Solver = Literal["rk4", "tsit5", "dopri8", "kvaerno5"]


class _Traced:
    """Marker for a :class:`Config` field whose value is traced (see :meth:`Config.split`)."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "TRACED"

    def __reduce__(self):
        return (_Traced, ())


TRACED = _Traced()

#: Config fields that are traced values, not compile-time constants: changing them never recompiles.
#: ``None`` stays static where it selects a form (``actuator_sharpness``/``limiter_sharpness`` = ``None``: the
#: exact actuator forms); only counts (steps, saves), flags and model choices are static.
TRACED_FIELDS = ("dt", "t_end", "t_acquire", "rtol", "atol", "actuator_sharpness", "limiter_sharpness")


@dataclasses.dataclass(frozen=True)
class Config:
    """Configuration: model choices, counts and flags (static: changing them retraces) and the step, horizon,
    tolerances and smooth-form sharpness values (:data:`TRACED_FIELDS`: traced, changing them does not
    recompile as long as the step count ``round(t_end / dt)`` stays the same).

    Attributes:
        controller: station attitude control: ``"simple_cmg"`` (Fig 3-2), ``"rcs_proportional"`` (4.1.5.3.2),
            ``"cmg3pm"`` (GE three-parallel-mount CMG, 4.1.5.3.1), ``"jets16"`` (16-jet RCS, Fig 3-4),
            ``"jets6"`` (six-thruster RCS, 3.1.2) or ``"none"``.
        orbit_model: ``"brouwer"`` (Brouwer-Lyddane, 4.1.6; default) or ``"circular"`` (Keplerian).
        ocs: ``"continuous"`` (4.1.5.4), ``"bangbang"`` (Ball Brothers drive, 3.2.2) or ``"none"`` (drivers free
            or locked, no drive torque).
        wobble_damper: add the wobble damper (Fig 3-3) to the station actuators.
        cmg_desat: with ``controller = "cmg3pm"``: ``"rcs16"``/``"rcs6"`` jets unload the CMG momentum above
            ``cmg3pm.desat_band``, ``"none"`` (default) no unloading.
        actuator_sharpness: ``None`` (default) for the exact forms of the full actuators (latches updated once
            per RK4 step, :mod:`stariss_jax.sim.discrete`), a float ``s`` for their smooth forms with every
            sharpness parameter multiplied by ``s`` (for gradients; diffrax solvers need it).
        locks: ((driver 1 roll, driver 1 vane), (driver 2 roll, driver 2 vane)) locked flags (4.1.3.3).
        drivers_start_on_sun: start the drivers with their normals on the sun (overrides initial angles).
        limiter_sharpness: ``None`` for the exact torque limiter, a float for its smooth form (gradients).
        solver: ``"rk4"`` (fixed step under ``lax.scan``), ``"tsit5"``/``"dopri8"`` (adaptive explicit, diffrax),
            ``"kvaerno5"`` (implicit, diffrax).
        dt: step [s] (rk4) or initial step (diffrax); t_end: final time [s]; save_every: output stride in steps
            (rk4) — diffrax saves on the same grid.
        rtol, atol: diffrax tolerances; max_steps: diffrax step budget.
        t_acquire: start of the "after acquisition" window of the summary [s].
        array_model: ``"rigid"`` (rigid arrays, ``Params.arrays`` is a ``RigidArrayParams``), ``"hybrid"``
            (flexible arrays in hybrid coordinates, exact rigid mass, 4.1.4 with Likins) or ``"synthetic"``
            (the report's synthetic-mode completion, 4.1.4.2); see :mod:`stariss_jax.bodies.flexible`.
        synthetic_integration: how the synthetic modes advance: ``"continuous"`` (with the rest of the state),
            ``"zoh"`` (the report's zero-order-hold difference equation once per step) or ``"steady_state"``
            (quasi-static, the report's steady-state option).
        orbit_sample_steps: the orbit frame is sampled every ``orbit_sample_steps`` steps and the RK4 stages
            interpolate it (cubic, relative error ``(2 n h)^4 / 24`` for the sample spacing ``h =
            orbit_sample_steps * dt`` and orbital rate ``n``: 1e-13 at the default 200 steps of 5 ms, 4e-9 at 40 ms,
            :mod:`stariss_jax.orbit.sampled`); 0 evaluates the orbit model at every stage time. A count, so that
            the sample grid does not depend on the traced ``dt``.
    """

    controller: Controller = "simple_cmg"
    orbit_model: Literal["circular", "brouwer"] = "brouwer"
    ocs: Literal["continuous", "bangbang", "none"] = "continuous"
    locks: tuple[tuple[bool, bool], tuple[bool, bool]] = ((False, False), (False, False))
    drivers_start_on_sun: bool = True
    limiter_sharpness: float | None = None
    solver: Solver = "rk4"
    dt: float = 0.005
    t_end: float = 200.0
    save_every: int = 20
    rtol: float = 1e-8
    atol: float = 1e-10
    max_steps: int = 2_000_000
    t_acquire: float = 0.0
    array_model: Literal["rigid", "hybrid", "synthetic"] = "rigid"
    synthetic_integration: Literal["continuous", "zoh", "steady_state"] = "continuous"
    orbit_sample_steps: int = 200
    wobble_damper: bool = False
    cmg_desat: Literal["none", "rcs16", "rcs6"] = "none"
    actuator_sharpness: float | None = None

    #: Set only on the static half made by :meth:`split`: the step count there is fixed while ``dt`` and
    #: ``t_end`` are traced. ``None`` elsewhere (the count is derived from ``t_end / dt``).
    fixed_n_steps: int | None = None

    @property
    def n_steps(self) -> int:
        if self.fixed_n_steps is not None:
            return self.fixed_n_steps
        return int(round(self.t_end / self.dt))

    def split(self) -> tuple["Config", dict]:
        """Split into ``(static, traced)``: ``static`` is hashable and keeps every count, flag and model choice;
        ``traced`` maps each field of :data:`TRACED_FIELDS` to a float64 array.

        The static half has the traced fields replaced by :data:`TRACED` (or kept ``None`` where ``None``
        selects a model form, e.g. the exact actuators), and the step count fixed. Two configurations that
        differ only in traced values therefore share one compilation; :meth:`merge` puts the values back
        (inside ``jit``, as tracers).
        """
        values = {}
        static = {"fixed_n_steps": self.n_steps}
        for name in TRACED_FIELDS:
            v = getattr(self, name)
            if v is None or v is TRACED:
                continue
            values[name] = jnp.asarray(v, dtype=jnp.float64)
            static[name] = TRACED
        return dataclasses.replace(self, **static), values

    def merge(self, values: dict) -> "Config":
        """The inverse of :meth:`split`: the static half with the traced values put back."""
        return dataclasses.replace(self, **values)

    @property
    def locked_flat(self) -> tuple[bool, bool, bool, bool]:
        return tuple(bool(x) for pair in self.locks for x in pair)

    def replace(self, **kw) -> "Config":
        if "dt" in kw or "t_end" in kw:
            kw.setdefault("fixed_n_steps", None)
        return dataclasses.replace(self, **kw)


def _leaf_paths(tree, prefix=""):
    out = {}
    if isinstance(tree, eqx.Module):
        for f in dataclasses.fields(tree):
            out.update(_leaf_paths(getattr(tree, f.name), f"{prefix}{f.name}."))
    else:
        out[prefix[:-1]] = tree
    return out


def param_paths(params: Params) -> dict[str, jax.Array]:
    """All dotted parameter paths of ``params`` with their values, e.g. ``{"acs.k_attitude": Array(...)}``."""
    return _leaf_paths(params)


def get_path(params: Params, path: str):
    """Value of the leaf at dotted ``path``; raises ``KeyError`` naming the path when it does not exist."""
    obj = params
    for part in path.split("."):
        if not isinstance(obj, eqx.Module) or not hasattr(obj, part):
            raise KeyError(f"unknown parameter path '{path}' (see 'stariss-jax params CASE')")
        obj = getattr(obj, part)
    if isinstance(obj, eqx.Module):
        raise KeyError(f"parameter path '{path}' names a group, not a value")
    return obj


def set_path(params: Params, path: str, value):
    """Return a copy of ``params`` with the leaf at ``path`` replaced by ``value`` (same shape, float64).

    Works on traced values, so ``grad``/``vmap`` with respect to any leaf go through this function.
    """
    old = get_path(params, path)
    value = jnp.asarray(value, dtype=jnp.float64)
    if not isinstance(value, jax.core.Tracer) and value.shape != jnp.shape(old):
        value = jnp.broadcast_to(value, jnp.shape(old))
    parts = path.split(".")
    return eqx.tree_at(lambda p: _walk(p, parts), params, value)


def _walk(obj, parts):
    for part in parts:
        obj = getattr(obj, part)
    return obj
