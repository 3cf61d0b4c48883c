"""The Phase III adapter: a flexible spinning (artificial-G) station in hybrid coordinates (report 4.3).

The mechanics are the multibody core with the modal station of :mod:`stariss_jax.multibody.modal_station`, as in
Phase II (:mod:`stariss_jax.sim.phase2`), with no drivers: Phase III carries only non-controllable appendages
(report line 487). The system is

* the station: free-free elastic modes of a station of node masses, rigid-body modes removed
  (:class:`~stariss_jax.multibody.modal_station.StationModesParams`), its frame ``S`` with ``X`` = the spin axis;
* flexible appendages fixed at station nodes (cantilever modes, e.g. the artificial-G array,
  :class:`~stariss_jax.multibody.modal_station.FixedFlexParams`) and rigid ones
  (:class:`~stariss_jax.multibody.fixed.FixedAppendageParams`, ``root`` from the node, node frame);
* the wobble damper (report 3.1.1, Fig 3-3, lines 266-276; :mod:`stariss_jax.control.wobble`) at a station node:
  its torque on the station (station axes) is applied as a couple at the node's frame (the actuator protocol's
  wrench at a node, as Phase II applies its station actuator), and its stored momentum is added to the system's;
* no orbit, no gravity gradient (free space).

Every Coriolis and centrifugal term of the spinning base is in the kinematics (exact hybrid coordinates, 4.3.3);
what a linear modal model misses is the geometric stiffness of the centrifugal pre-load (Kane, Ryan and Banerjee
1987). With ``config.geometric_stiffness`` (default) the appendages get the modal generalised force
``-K_g(w) eta_f``, ``K_g(w) = sum_b c_b(w) B_b`` the modal geometric stiffness of the steady pre-stress of their FE
model (:mod:`stariss_jax.structures.spin_stiffening`), evaluated with the CURRENT angular velocity ``w`` of the
appendage's node frame (quasi-static pre-stress). The station gets the same kind of force, ``-K_gs(w_s) eta_s``
on its free-free modes, ``K_gs`` the modal geometric stiffness of the station FE model's steady-spin pre-stress
by inertia relief (:mod:`stariss_jax.structures.free_prestress`: the station's node masses and inertias and the
appendages' undeformed masses reacted at their nodes, balanced by the system's rigid-body d'Alembert loads),
evaluated with the current station rate ``w_s``; it is built at load when the station's FE model is known
(``[station_modes] structure``, by default the ``source`` in the modal data's ``modes.json``) and is on with the
same switch. Off, the model is the report's mass-only one.

Conserved quantities: the pre-stress forces act on modal coordinates only, so linear and angular momentum are
conserved exactly with or without it; the energy ``T + U`` (kinetic + modal strain) is conserved with the
geometric stiffness off (with it on, ``eta^T K_g(w) eta / 2`` depends on ``w``, and is not a potential).

Initial state: the steady-spin equilibrium. ``w = Omega e_x`` (``params.initial.spin_rate``, traced), the mass
centre at rest, and the modal coordinates at the static centrifugal deflection: one Newton step ``eta = -J^-1 R(0)``
on the modal accelerations ``R`` of the vector field at zero modal rates, repeated ``NEWTON_STEPS`` times (the
residual converges quadratically: the inertia follows the deflection); its derivatives in ``Omega`` and every other
parameter come from the implicit-function theorem at the root (``lax.custom_root``), not from the iterates. With the wobble damper the
steady state is the tilted spin ``w_T = -h_T / (I_T - I_x)`` per transverse axis (:mod:`stariss_jax.control.wobble`),
used as the base state; then the disturbance ``params.initial.transverse_rate`` (3,) is added.

Channels (per saved instant; station axes unless said):
* ``spin_rate`` [rad/s]: ``w_x``;
* ``coning_angle`` [rad]: the angle between the total angular momentum ``H`` (about the mass centre, wheel
  included) and the station spin axis ``X``: ``atan2(|H_T|, H_x)``;
* ``nutation_angle`` [rad]: the angle between ``w`` and ``H`` (zero in steady spin, also in the damper's tilted
  steady spin);
* ``g_level`` (n_crew,) [g]: ``|w x (w x (q_k - c))| / 9.80665`` at the crew nodes ``q_k`` (undeformed), ``c`` the
  undeformed system mass centre;
* ``fixed_flex_root_force``/``_moment`` (F, 3): carrier -> appendage at its root, node frame [N, N m];
  ``fixed_root_force``/``_moment`` for the rigid ones;
* ``angular_momentum`` (3,) inertial components [N m s], ``linear_momentum`` (3,) station axes [N s];
  ``energy`` [J]: mechanical, plus with the damper its gimbal's ``J alpha' w_x + J alpha'^2 / 2`` (``w`` the
  damper node's rate). The wheel's relative spin is held by its own motor, whose work ``d(w . h)/dt`` is left
  out with the wheel's spin energy, so that the only power into this energy is the gimbal motor's
  ``wobble_motor_power`` (up to ``J alpha' w_x'``, the gimbal's share of the spin acceleration, which the
  damper's gimbal equation neglects: docs/phase3.md, "Energy with the wobble damper");
* ``wobble_angle``, ``wobble_rate``, ``wobble_momentum`` (3,), ``wobble_torque`` (3,), ``wobble_motor_power``
  [W] (``T_M alpha'``) (with the damper);
* ``station_modal_coordinate``, ``fixed_flex_modal_coordinate``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from stariss_jax.control import wobble as W
from stariss_jax.fusion import small_dots_fused
from stariss_jax.frames.rotations import dcm_from_quat, quat_derivative
from stariss_jax.integrate.rk4 import rk4_solve
from stariss_jax.multibody import modal_station as ms
from stariss_jax.multibody.fixed import FixedAppendageParams, no_fixed_appendages
from stariss_jax.multibody.mechanics import FlexStack, RigidStack, rigid_stack
from stariss_jax.multibody.system import System
from stariss_jax.params_spec import param
from stariss_jax.sim import simulate as phase1_simulate  # RK4_CHECKPOINT, read when traced

G0 = 9.80665
#: Newton steps of the steady-spin equilibrium solve (:func:`initial_state`).
NEWTON_STEPS = 3
#: structure axes -> station axes of the artificial-G data: structure Z (the spin axis of the data) -> station X
#: (the wobble damper's spin axis, line 266), a cyclic permutation: station (X, Y, Z) = structure (Z, X, Y) [C3].
Z_TO_X = ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))


class Phase3Initial(eqx.Module):
    """spin_rate () [rad/s] steady spin about station X; transverse_rate (3,) [rad/s] disturbance on top of the
    steady spin (station axes). Report 4.3 (line 4714: the Phase III example at 4 RPM); design notes 2.4."""

    spin_rate: jax.Array = param("rad/s", (), "steady spin rate about station X (the run starts from the "
                                 "steady-spin equilibrium at this rate; e.g. \"4 rpm\")", interval=(0.0, np.inf))
    transverse_rate: jax.Array = param("rad/s", (3,), "transverse-rate disturbance added to the steady spin, "
                                       "station axes", case_default=0.0, broadcast=True)


class Phase3Disturbance(eqx.Module):
    """Disturbances on top of the steady spin (issue 12; report 4.3: crew motion, docking, jet firings), at station
    nodes (``Phase3Config.impulse_node`` / ``jet_node``), in the node's frame axes (station axes when undeformed).

    impulse (3,) [N s]: an impulse at t = 0 (a docking contact or a crew push-off, short against every kept mode:
    applied as a jump of the generalised speeds, ``M dnu = B^T impulse``, ``B`` the node point's partial
    velocities). jet_force (3,) [N]: a body-fixed jet at its node, on for ``jet_start <= t < jet_start +
    jet_duration`` [s] (a rectangular pulse; the switching instants fall on the RK4 step grid: differentiable in
    the force, not in the timing)."""

    impulse: jax.Array = param("N*s", (3,), "impulse at t = 0 at config.impulse_node (docking / crew push-off), "
                               "node-frame axes", case_default=0.0, broadcast=True)
    jet_force: jax.Array = param("N", (3,), "jet force at config.jet_node, node-frame axes, during the firing",
                                 case_default=0.0, broadcast=True)
    jet_start: jax.Array = param("s", (), "start of the jet firing", interval=(0.0, np.inf), case_default=0.0)
    jet_duration: jax.Array = param("s", (), "duration of the jet firing", interval=(0.0, np.inf),
                                    case_default=0.0)


class Phase3Params(eqx.Module):
    """Parameters of a Phase III case (every leaf traced: vmap/grad friendly).

    Attributes:
        station: modal data of the station (station axes, X = spin axis).
        fixed_flex: flexible appendages fixed at nodes, or ``None``.
        fixed: rigid appendages fixed at nodes (``root`` from the node, node frame; ``cg`` from the root).
        wobble: the wobble damper's parameters.
        initial: spin rate and disturbance.
        geometric: (F, 6, N_f, N_f) modal geometric stiffness of each flexible appendage's spin pre-load per unit
            spin tensor (node-frame coefficients ``spin_tensor_coefficients(w_node)``), or ``None``.
        disturbance: impulse and jet firing on top of the steady spin (:class:`Phase3Disturbance`), or ``None``.
        station_geometric: (6, N, N) modal geometric stiffness of the station's own spin pre-stress (free-free,
            inertia relief: :func:`station_geometric_basis`) per unit spin tensor, station-axes coefficients
            ``spin_tensor_coefficients(w_s)``, on the station's modes as stored (``station.shapes``), or ``None``.
    """

    station: ms.StationModesParams
    fixed_flex: ms.FixedFlexParams | None
    fixed: FixedAppendageParams
    wobble: W.WobbleParams
    initial: Phase3Initial
    geometric: jax.Array | None = param(
        "kg*m^2", ("n_fixed_flex", 6, "n_modes", "n_modes"), "modal geometric stiffness of each flexible "
        "appendage's spin pre-load per unit spin tensor, node-frame coefficients (from its FE model at load)",
        source="data", default=None)
    station_geometric: jax.Array | None = param(
        "kg*m^2", (6, "n_station_modes", "n_station_modes"), "modal geometric stiffness of the station's own "
        "steady-spin pre-stress (free-free, inertia relief) per unit spin tensor, station-axes coefficients "
        "(from the station FE model at load)", source="data", default=None)
    disturbance: Phase3Disturbance | None = None


@dataclasses.dataclass(frozen=True)
class Phase3Config:
    """Static choices of a Phase III case (hashable).

    Attributes:
        dt [s]; n_steps; save_every: RK4 step, steps, saved every so many steps.
        fixed_nodes, fixed_flex_nodes: node row of each rigid / flexible fixed appendage.
        inertia_nodes: node rows whose inertia is carried (rigid rows on their node frames).
        crew_nodes: node rows of the g-level channel. wobble_node: node row of the wobble damper.
        wobble: the damper is in the loop. geometric_stiffness: add the spin pre-load stiffness.
        smooth: smooth form of the damper's rate limiter (differentiable).
        node_ids: the data's node labels.
        impulse_node, jet_node: node rows of the disturbance impulse and of the jet (``None``: no such
            disturbance; ``params.disturbance``).
        spin_limit [rad/s], spin_limit_reason: the spin rate from which the linear pre-stress model is not valid
            (a pre-tensioned string of a flexible appendage goes slack: :func:`string_slack_limit`; ``inf`` when
            none), derived at load, and what gives it; :func:`spin_validity` reads them.
    """

    dt: float = 0.005
    n_steps: int = 1000
    save_every: int = 20
    fixed_nodes: tuple = ()
    fixed_flex_nodes: tuple = ()
    inertia_nodes: tuple = ()
    crew_nodes: tuple = ()
    wobble_node: int = 0
    wobble: bool = False
    geometric_stiffness: bool = True
    smooth: bool = True
    node_ids: tuple = ()
    spin_limit: float = float("inf")
    spin_limit_reason: str = ""
    impulse_node: int | None = None
    jet_node: int | None = None

    @property
    def node_frames(self) -> tuple:
        used = set(self.fixed_nodes) | set(self.fixed_flex_nodes) | set(self.inertia_nodes) | {self.wobble_node}
        used |= {k for k in (self.impulse_node, self.jet_node) if k is not None}
        return tuple(sorted(used))

    def slot(self, node: int) -> int:
        return 1 + self.node_frames.index(node)

    def replace(self, **kw) -> "Phase3Config":
        return dataclasses.replace(self, **kw)

    # ---- horizon and traced step (the command line's --t-end / --dt; stariss_jax/sim/formulations.py)
    @property
    def t_end(self) -> float:
        """Horizon [s]: ``n_steps * dt`` (the step count is the static quantity; a case file's ``t_end`` is
        rounded down to whole output intervals by the loader and by :meth:`with_horizon`)."""
        return self.n_steps * self.dt

    def with_horizon(self, t_end: float | None = None, dt: float | None = None,
                     save_every: int | None = None) -> "Phase3Config":
        """A copy with a new horizon ``t_end`` [s] and/or step ``dt`` [s] and/or output stride: ``n_steps`` is
        re-derived as the loader does, ``round(t_end / dt)`` rounded down to a multiple of ``save_every`` (at
        least one output interval). ``t_end`` left out keeps the current horizon. Raises ``ValueError`` naming
        ``config.dt`` / ``config.t_end`` / ``config.save_every`` for a non-positive value."""
        dt = self.dt if dt is None else float(dt)
        t_end = self.t_end if t_end is None else float(t_end)
        se = self.save_every if save_every is None else save_every
        for k, v in (("dt", dt), ("t_end", t_end), ("save_every", se)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"field 'config.{k}': must be positive, got {v}")
        if int(se) != se:
            raise ValueError(f"field 'config.save_every': expected a whole number of steps, got {se}")
        se = int(se)
        n = max(se, int(round(t_end / dt)) // se * se)
        return dataclasses.replace(self, dt=dt, n_steps=n, save_every=se)

    def split(self) -> tuple["Phase3Config", dict]:
        """``(static, traced)``: the step ``dt`` traced (changing it does not recompile while ``n_steps`` stays),
        everything else static, as :meth:`stariss_jax.sim.model.Config.split` does for Phase I."""
        from stariss_jax.sim.model import TRACED

        if self.dt is TRACED:
            return self, {}
        return dataclasses.replace(self, dt=TRACED), {"dt": jnp.asarray(self.dt, dtype=jnp.float64)}

    def merge(self, values: dict) -> "Phase3Config":
        """The inverse of :meth:`split` (inside ``jit`` the step is a tracer)."""
        return dataclasses.replace(self, **values)


class Phase3State(eqx.Module):
    """q_is (4,) scalar-first quaternion (station -> inertial); r_i (3,) reference point, inertial [m];
    v_s, w_s (3,) station axes [m/s, rad/s]; eta_s, eta_s_dot (N,); eta_f, eta_f_dot (F, N_f) or ``None``;
    wobble: :class:`~stariss_jax.control.wobble.WobbleState` or ``None``."""

    q_is: jax.Array
    r_i: jax.Array
    v_s: jax.Array
    w_s: jax.Array
    eta_s: jax.Array
    eta_s_dot: jax.Array
    eta_f: jax.Array | None = None
    eta_f_dot: jax.Array | None = None
    wobble: W.WobbleState | None = None


class Prepared3(eqx.Module):
    """Parameter-only quantities (computed once per simulation)."""

    system: System = eqx.field(static=True)
    body: ms.StationBody
    rigid: RigidStack
    fixed_flex: FlexStack | None
    mass: jax.Array
    centre: jax.Array
    inertia: jax.Array


def system_of(params: Phase3Params, config: Phase3Config) -> System:
    """The Phase III topology: the modal station's node frames, no joints, rigid rows (fixed appendages, node
    inertias) and the flexible fixed appendages."""
    slot = {k: 1 + i for i, k in enumerate(config.node_frames)}
    rigid_frames = tuple(slot[k] for k in config.fixed_nodes) + tuple(slot[k] for k in config.inertia_nodes)
    kinds = ("fixed",) * len(config.fixed_nodes) + ("node",) * len(config.inertia_nodes)
    return System(joint_mirror=(), locked=(), rigid_frames=rigid_frames, rigid_kinds=kinds, flex_frames=(),
                  appendage_model="rigid", n_modes=0, n_station_modes=int(params.station.frequency.shape[0]),
                  node_frames=config.node_frames, joint_parent=(),
                  fixed_flex_frames=tuple(slot[k] for k in config.fixed_flex_nodes))


def rigid_totals(params: Phase3Params, config: Phase3Config):
    """Mass [kg], mass centre from the reference point [m] (3,) and inertia about it [kg m^2] (3, 3) of the
    undeformed system (station, rigid and flexible appendages), station axes."""
    st = params.station
    mk, qk = [st.node_mass], [st.node_position]
    J = jnp.sum(st.node_inertia, axis=0)
    fx = params.fixed
    nf = np.asarray(config.fixed_nodes, dtype=int)
    if nf.size:
        mk.append(fx.mass)
        qk.append(st.node_position[nf] + fx.root + fx.cg)
        J = J + jnp.sum(fx.inertia, axis=0)
    if params.fixed_flex is not None and config.fixed_flex_nodes:
        ff = params.fixed_flex
        nff = np.asarray(config.fixed_flex_nodes, dtype=int)
        pos = st.node_position[nff][:, None, :] + ff.root[:, None, :] + ff.point_position
        mk.append(ff.point_mass.reshape(-1))
        qk.append(pos.reshape(-1, 3))
    m, q = jnp.concatenate(mk), jnp.concatenate(qk)
    mass = jnp.sum(m)
    c = jnp.einsum("k,ka->a", m, q) / mass
    d = q - c[None, :]
    I = jnp.einsum("k,ka,kb->ab", m, d, d)
    return mass, c, jnp.trace(I) * jnp.eye(3) - I + J


def prepare(params: Phase3Params, config: Phase3Config) -> Prepared3:
    system = system_of(params, config)
    st, fx = params.station, params.fixed
    nf = np.asarray(config.fixed_nodes, dtype=int)
    ni = np.asarray(config.inertia_nodes, dtype=int)
    if fx.mass.shape[0] != nf.size:
        raise ValueError(f"Phase3Config.fixed_nodes: {nf.size} nodes for {fx.mass.shape[0]} rigid fixed appendages")
    nff = 0 if params.fixed_flex is None else params.fixed_flex.root.shape[0]
    if len(config.fixed_flex_nodes) != nff:
        raise ValueError("Phase3Config.fixed_flex_nodes: one node per row of Phase3Params.fixed_flex")
    rig = rigid_stack(jnp.concatenate([fx.root, jnp.zeros((ni.size, 3))]),
                      jnp.concatenate([fx.mass, jnp.zeros(ni.size)]),
                      jnp.concatenate([fx.cg, jnp.zeros((ni.size, 3))]),
                      jnp.concatenate([fx.inertia, st.node_inertia[ni]]))
    ffx = ms.fixed_flex_stack(params.fixed_flex) if nff else None
    mass, c, inertia = rigid_totals(params, config)
    return Prepared3(system=system, body=ms.station_body(st), rigid=rig, fixed_flex=ffx, mass=mass, centre=c,
                     inertia=inertia)


def _geometric_force(params, config, frames, eta_f):
    """``-K_g(w_node) eta_f`` (F, N_f) with ``w_node`` each appendage's node-frame angular velocity."""
    from stariss_jax.structures.spin_stiffening import spin_tensor_coefficients

    slots = np.asarray([config.slot(k) for k in config.fixed_flex_nodes], dtype=int)
    Om = frames.Om[slots]  # (F, 3) node-frame components
    c = jax.vmap(spin_tensor_coefficients)(Om)  # (F, 6)
    Kg = jnp.einsum("fb,fbnm->fnm", c, params.geometric)
    return -jnp.einsum("fnm,fm->fn", Kg, eta_f), Kg


def _station_geometric_force(params, w_s, eta_s):
    """``-K_gs(w_s) eta_s`` (N,): the station's own pre-stress, ``w_s`` the station rate (station axes)."""
    from stariss_jax.structures.spin_stiffening import spin_tensor_coefficients

    Kg = jnp.tensordot(spin_tensor_coefficients(w_s), params.station_geometric, axes=1)
    return -Kg @ eta_s


def evaluate(t, state: Phase3State, params: Phase3Params, config: Phase3Config, prep: Prepared3 | None = None):
    """The model at one instant: ``(state_dot, channels)`` (see the module docstring)."""
    prep = prepare(params, config) if prep is None else prep
    system, body = prep.system, prep.body
    N = system.n_station_modes
    nu = jnp.concatenate([state.v_s, state.w_s, state.eta_s_dot])
    has_ff = bool(config.fixed_flex_nodes)
    # the wobble damper at its node (sensed rate: the node's, to first order in the deflection)
    k_w = config.wobble_node
    G2w = body.G2[k_w]
    w_node = state.w_s + G2w @ state.eta_s_dot
    torque = jnp.zeros(3)
    h_dev = jnp.zeros(3)
    wob_dot, wo = None, None
    if config.wobble:
        wob_dot, wo = W.wobble_derivative(t, state.wobble, params.wobble, W.WobbleInputs(w_node, prep.inertia),
                                          config.smooth)
        torque, h_dev = wo["torque_on_station_s"], wo["momentum_s"]
    q_app = jnp.zeros(system.n_speeds)
    if config.geometric_stiffness and params.station_geometric is not None and N:
        # the station's own pre-stress: -K_gs(w_s) eta_s on its modal coordinates only (momentum stays exact)
        nr = system.n_rigid_speeds
        q_app = q_app.at[nr:nr + N].add(_station_geometric_force(params, state.w_s, state.eta_s))
    node_wrench = [(config.slot(k_w), jnp.zeros(3), torque)]
    if config.jet_node is not None and params.disturbance is not None:
        d = params.disturbance
        on = (t >= d.jet_start) & (t < d.jet_start + d.jet_duration)
        node_wrench.append((config.slot(config.jet_node), jnp.where(on, d.jet_force, 0.0 * d.jet_force),
                            jnp.zeros(3)))

    q_ff, Kg, fr0 = None, None, None
    if has_ff and config.geometric_stiffness and params.geometric is not None:
        # node frames' angular velocities do not depend on the accelerations: take them from the kinematics (and
        # hand the frames to the mechanics, which would otherwise compute them again)
        fr0 = ms.modal_frames(system, body, jnp.zeros((0, 3)), jnp.zeros((0, 2)), nu, state.eta_s)
        q_ff, Kg = _geometric_force(params, config, fr0, state.eta_f)
    mech = ms.modal_mechanics(system, body, jnp.zeros((0, 3)), prep.rigid, None, jnp.zeros((0, 2)), nu,
                              (state.eta_s, jnp.zeros((0, 0))), (state.eta_s_dot, jnp.zeros((0, 0))), q_app,
                              node_wrench=node_wrench, ffx=prep.fixed_flex, eta_f=state.eta_f,
                              eta_f_dot=state.eta_f_dot, q_fixed_flex=q_ff, frames=fr0)
    nu_dot = mech["nu_dot"]
    C_si = dcm_from_quat(state.q_is)  # station -> inertial
    state_dot = Phase3State(
        q_is=quat_derivative(state.q_is, state.w_s), r_i=C_si @ state.v_s,
        v_s=nu_dot[0:3], w_s=nu_dot[3:6], eta_s=state.eta_s_dot, eta_s_dot=nu_dot[6:6 + N],
        eta_f=state.eta_f_dot, eta_f_dot=mech.get("eta_f_ddot"), wobble=wob_dot)

    H_s = mech["momentum_s"] + h_dev
    w = state.w_s
    H_T = jnp.sqrt(H_s[1] ** 2 + H_s[2] ** 2 + 1e-300)
    cosn = jnp.dot(w, H_s) / (jnp.linalg.norm(w) * jnp.linalg.norm(H_s) + 1e-300)
    sinn = jnp.linalg.norm(jnp.cross(w, H_s)) / (jnp.linalg.norm(w) * jnp.linalg.norm(H_s) + 1e-300)
    crew = np.asarray(config.crew_nodes, dtype=int)
    d = body.node_position[crew] - prep.centre[None]
    acc = jnp.cross(w[None], jnp.cross(w[None], d))
    # linear momentum: the generalised momentum conjugate to v_s (station axes)
    energy = mech["energy"]
    if config.wobble:
        # the gimbal's kinetic energy beyond the rigid share (J alpha' w_x + J alpha'^2 / 2); the wheel motor's
        # work d(w . h)/dt is outside (module docstring), so d(energy)/dt = T_M alpha' (+ J alpha' w_x')
        a_dot = state.wobble.alpha_dot
        energy = energy + params.wobble.j_gimbal * a_dot * (w_node[0] + 0.5 * a_dot)
    ch = {
        "spin_rate": w[0],
        "station_rate": w,
        "coning_angle": jnp.arctan2(H_T, H_s[0]),
        "nutation_angle": jnp.arctan2(sinn, cosn),
        "g_level": jnp.sqrt(jnp.sum(acc**2, axis=1) + 1e-300) / G0,
        "angular_momentum": C_si @ H_s,
        "angular_momentum_s": H_s,
        "energy": energy,
        "station_modal_coordinate": state.eta_s,
    }
    fixed = [i for i, k in enumerate(system.rigid_kinds) if k == "fixed"]
    if fixed:
        ch["fixed_root_force"] = mech["rigid_loads"][np.asarray(fixed), :3]
        ch["fixed_root_moment"] = mech["rigid_loads"][np.asarray(fixed), 3:]
    if has_ff:
        ch["fixed_flex_root_force"] = mech["fixed_flex_loads"][:, :3]
        ch["fixed_flex_root_moment"] = mech["fixed_flex_loads"][:, 3:]
        ch["fixed_flex_modal_coordinate"] = state.eta_f
    if config.wobble:
        ch.update(wobble_angle=state.wobble.alpha, wobble_rate=state.wobble.alpha_dot, wobble_momentum=h_dev,
                  wobble_torque=torque, wobble_motor_power=wo["motor_torque"] * state.wobble.alpha_dot)
    return state_dot, ch


def derivative(t, state, params, config, prep=None) -> Phase3State:
    return evaluate(t, state, params, config, prep)[0]


def generalised_mass(state: Phase3State, params: Phase3Params, config: Phase3Config, prep=None):
    """Generalised mass matrix ``(v_s, w_s, eta_s', eta_f')`` at ``state`` and the speeds in that order."""
    prep = prepare(params, config) if prep is None else prep
    M = ms.modal_generalised_mass(prep.system, prep.body, jnp.zeros((0, 3)), prep.rigid, None, jnp.zeros((0, 2)),
                                  state.eta_s, None, prep.fixed_flex, state.eta_f)
    nu = jnp.concatenate([state.v_s, state.w_s, state.eta_s_dot])
    if config.fixed_flex_nodes:
        nu = jnp.concatenate([nu, state.eta_f_dot.reshape(-1)])
    return M, nu


def linear_momentum(state, params, config, prep=None):
    """Linear momentum (3,) [N s], station axes: the rows of ``v_s`` of ``M nu``."""
    M, nu = generalised_mass(state, params, config, prep)
    return (M @ nu)[0:3]


def _with_eta(state: Phase3State, x, N):
    eta_f = None if state.eta_f is None else x[N:].reshape(state.eta_f.shape)
    return eqx.tree_at(lambda s: (s.eta_s, s.eta_f), state, (x[:N], eta_f), is_leaf=lambda v: v is None)


def _at_rest_centre(state, params, config, prep):
    """``state`` with ``v_s`` set so that the mass centre is at rest (the linear momentum is affine in ``v_s``
    with slope ``m E``: one exact correction)."""
    P = linear_momentum(state, params, config, prep)
    return eqx.tree_at(lambda s: s.v_s, state, state.v_s - P / prep.mass)


def initial_state(params: Phase3Params, config: Phase3Config, prep: Prepared3 | None = None) -> Phase3State:
    """The steady-spin equilibrium with the disturbance on top (module docstring).

    Compiled as one program (``equinox.filter_jit``: the arrays of ``params`` and ``prep`` traced, ``config``
    static), also when called outside ``jit``: run operation by operation it compiled ~300 one-operation programs
    on its first call, 9-15 CPU s against 5.6-9.5 s for the one program (docs/testing.md, "Session 12"). Inside a
    caller's ``jit``/``grad``/``vmap`` it is traced into the caller's program as before; so is a call whose
    ``config`` holds a traced value (``dt`` of a traced step: not hashable, so not a static argument)."""
    try:
        hash(config)
    except TypeError:
        return _initial_state(params, config, prep)
    return _initial_state_compiled(params, config, prep)


def _initial_state(params: Phase3Params, config: Phase3Config, prep: Prepared3 | None) -> Phase3State:
    prep = prepare(params, config) if prep is None else prep
    N = params.station.frequency.shape[0]
    Om = params.initial.spin_rate
    z = jnp.zeros(N)
    zf = None if params.fixed_flex is None else jnp.zeros(params.fixed_flex.frequency.shape)
    wob = None
    w0 = jnp.stack([Om, 0.0 * Om, 0.0 * Om])
    if config.wobble:
        wob = W.wobble_initial_state(-np.pi / 2)
        hw = W.wobble_momentum_s(wob, params.wobble)
        di = jnp.diag(prep.inertia)
        # tilted steady spin with the wheel (control/wobble.py): w_T = -h_T / (I_T - I_x)
        w0 = w0 + jnp.stack([0.0 * Om, -hw[1] / (di[1] - di[0]), -hw[2] / (di[2] - di[0])])
    y = Phase3State(q_is=jnp.array([1.0, 0.0, 0.0, 0.0]), r_i=jnp.zeros(3), v_s=jnp.zeros(3), w_s=w0, eta_s=z,
                    eta_s_dot=z, eta_f=zf, eta_f_dot=zf, wobble=wob)
    n_eta = N + (0 if zf is None else zf.size)
    if n_eta:
        def resid(x):
            s = _at_rest_centre(_with_eta(y, x, N), params, config, prep)
            d = derivative(0.0, s, params, config, prep)
            r = d.eta_s_dot
            if zf is not None:
                r = jnp.concatenate([r, d.eta_f_dot.reshape(-1)])
            return r

        def newton_solve(f, x0):
            def value_twice(v):
                fv = f(v)
                return fv, fv

            def newton(_, x):
                # the residual is the primal of the Jacobian's jvp (aux): one copy of the vector field in the loop
                # body instead of two (a separate f(x)); the same arithmetic, so the same iterates bit for bit.
                # The programs that hold the start state are 7-23 % smaller (optimised HLO) and compile 10-20 %
                # faster (docs/testing.md, "Session 14")
                jac, r = jax.jacfwd(value_twice, has_aux=True)(x)
                return x - jnp.linalg.solve(jac, r)

            return jax.lax.fori_loop(0, NEWTON_STEPS, newton, x0)

        def tangent_solve(g, r):  # g: the residual's linearisation at the root (linear in its argument)
            return jnp.linalg.solve(jax.jacfwd(g)(r), r)

        # the deflection-dependent inertia makes R mildly nonlinear: three Newton steps (quadratic convergence,
        # residual ~1e-14 for phase3-free), each a linear solve. Derivatives by the implicit-function theorem
        # (lax.custom_root: d eta = -J^-1 dR at the root): one Jacobian at the root instead of derivatives of the
        # Newton iterates (second derivatives of the vector field), the same to the residual of the solve.
        y = _with_eta(y, jax.lax.custom_root(resid, jnp.zeros(n_eta), newton_solve, tangent_solve), N)
    y = eqx.tree_at(lambda s: s.w_s, y, y.w_s + params.initial.transverse_rate)
    y = _at_rest_centre(y, params, config, prep)
    if config.impulse_node is not None and params.disturbance is not None:
        y = apply_impulse(y, params, config, prep)
    return y


_initial_state_compiled = eqx.filter_jit(_initial_state)


def apply_impulse(state: Phase3State, params: Phase3Params, config: Phase3Config, prep: Prepared3 | None = None):
    """``state`` after the impulse ``params.disturbance.impulse`` (3,) [N s] at node ``config.impulse_node``
    (node-frame axes): the generalised speeds jump by ``dnu = M^-1 B^T P`` (``B`` the node point's partial
    velocities ``C JV_o``), which changes the linear momentum by ``P`` and the angular momentum about the mass
    centre by ``(x_k - c) x P`` (tests/test_phase3_disturbance.py)."""
    prep = prepare(params, config) if prep is None else prep
    system, body = prep.system, prep.body
    N = system.n_station_modes
    nu = jnp.concatenate([state.v_s, state.w_s, state.eta_s_dot])
    fr = ms.modal_frames(system, body, jnp.zeros((0, 3)), jnp.zeros((0, 2)), nu, state.eta_s)
    k = config.slot(config.impulse_node)
    Q = (fr.C[k] @ fr.JVo[k]).T @ params.disturbance.impulse
    M, nu_all = generalised_mass(state, params, config, prep)
    Q = jnp.concatenate([Q, jnp.zeros(nu_all.shape[0] - Q.shape[0])])
    dnu = jnp.linalg.solve(M, Q)  # speeds (v_s, w_s, eta_s', eta_f' flattened): generalised_mass's order
    new = eqx.tree_at(lambda s: (s.v_s, s.w_s, s.eta_s_dot), state,
                      (state.v_s + dnu[0:3], state.w_s + dnu[3:6], state.eta_s_dot + dnu[6:6 + N]))
    if state.eta_f is not None:
        new = eqx.tree_at(lambda s: s.eta_f_dot, new, state.eta_f_dot + dnu[6 + N:].reshape(state.eta_f_dot.shape))
    return new


def simulate(params: Phase3Params, config: Phase3Config, y0: Phase3State | None = None, n_steps: int | None = None,
             save_every: int | None = None, with_channels: bool = True):
    """Fixed-step RK4 (``config.dt``, ``n_steps`` steps, saved every ``save_every``): ``(ts, ys, channels)``.
    Pure in ``params`` (jit, grad, vmap over e.g. ``params.initial.spin_rate``). Reverse mode uses Phase I's checkpoint
    schedule (:data:`stariss_jax.sim.simulate.RK4_CHECKPOINT`, read when this is traced)."""
    prep = prepare(params, config)
    y0 = initial_state(params, config, prep) if y0 is None else y0
    n = config.n_steps if n_steps is None else n_steps
    se = config.save_every if save_every is None else save_every
    n_save = max(1, n // se)
    # reverse mode: the schedule of Phase I's simulate (session 11: 'stage' took 0.75 of 'block''s gradient time
    # on phase3-baseline, BENCHMARKS.md)
    ts, ys, _ = rk4_solve(lambda t, y: derivative(t, y, params, config, prep), y0, config.dt, n_save, se,
                          checkpoint=phase1_simulate.RK4_CHECKPOINT)
    ch = None
    if with_channels:
        # small products as multiply-sums (stariss_jax.fusion), as in phase2.simulate: a batched dot_general of
        # these channels under a vmap of runs otherwise hits an XLA CPU HLO-verifier bug
        fused = small_dots_fused(lambda t, y, p, pr: evaluate(t, y, p, config, pr)[1])
        ch = jax.vmap(fused, in_axes=(0, 0, None, None))(ts, ys, params, prep)
    return ts, ys, ch


def summary(ts, ch: dict, t_acquire: float = 0.0) -> dict:
    """Scalars of a run (jnp, differentiable; the shape of :func:`stariss_jax.sim.phase2.summary`):
    ``peak_root_moment_Nm`` / ``peak_root_force_N`` (largest over the flexible fixed appendages) and per appendage
    ``peak_fixed_flex_root_moment_Nm`` (F,), ``peak_fixed_root_moment_Nm`` for rigid ones; ``max_coning_angle_deg``,
    ``final_coning_angle_deg``, ``max_nutation_angle_deg``, ``final_nutation_angle_deg`` (after ``t_acquire``
    for the maxima); ``spin_rate_min_rpm``/``_max_rpm``; ``g_level_min``/``_max`` [g]; ``momentum_drift`` (relative)."""
    deg = 180.0 / np.pi
    after = ts >= t_acquire
    norm = lambda a: jnp.sqrt(jnp.sum(a**2, axis=-1) + 1e-300)  # noqa: E731
    out = {
        "max_coning_angle_deg": jnp.max(jnp.where(after, ch["coning_angle"], 0.0)) * deg,
        "final_coning_angle_deg": ch["coning_angle"][-1] * deg,
        "max_nutation_angle_deg": jnp.max(jnp.where(after, ch["nutation_angle"], 0.0)) * deg,
        "final_nutation_angle_deg": ch["nutation_angle"][-1] * deg,
        "spin_rate_min_rpm": jnp.min(ch["spin_rate"]) * 60 / (2 * np.pi),
        "spin_rate_max_rpm": jnp.max(ch["spin_rate"]) * 60 / (2 * np.pi),
    }
    H = ch["angular_momentum"]
    out["momentum_drift"] = jnp.max(norm(H - H[0][None])) / norm(H[0])
    if ch["g_level"].shape[-1]:
        out["g_level_min"] = jnp.min(ch["g_level"])
        out["g_level_max"] = jnp.max(ch["g_level"])
    if "fixed_flex_root_moment" in ch:
        m, f = norm(ch["fixed_flex_root_moment"]), norm(ch["fixed_flex_root_force"])
        out["peak_fixed_flex_root_moment_Nm"] = jnp.max(m, axis=0)
        out["peak_fixed_flex_root_force_N"] = jnp.max(f, axis=0)
        out["peak_root_moment_Nm"] = jnp.max(m)
        out["peak_root_force_N"] = jnp.max(f)
    if "fixed_root_moment" in ch:
        out["peak_fixed_root_moment_Nm"] = jnp.max(norm(ch["fixed_root_moment"]), axis=0)
        out["peak_fixed_root_force_N"] = jnp.max(norm(ch["fixed_root_force"]), axis=0)
    return out


#: Scalar summary keys of Phase III (usable as objectives; the flexible-appendage ones when the case has one).
SCALAR_KEYS = ("max_coning_angle_deg", "final_coning_angle_deg", "max_nutation_angle_deg",
               "final_nutation_angle_deg", "spin_rate_min_rpm", "spin_rate_max_rpm", "momentum_drift",
               "g_level_min", "g_level_max", "peak_root_moment_Nm", "peak_root_force_N")


# ------------------------------------------------------------------------------------------------ case files
def _rotate_station(st: ms.StationModesParams, P) -> ms.StationModesParams:
    """Station modal data in axes rotated by ``P`` (old -> new components)."""
    P = jnp.asarray(P)
    shapes = jnp.concatenate([jnp.einsum("ab,kbn->kan", P, st.shapes[:, :3]),
                              jnp.einsum("ab,kbn->kan", P, st.shapes[:, 3:])], axis=1)
    return eqx.tree_at(lambda s: (s.node_position, s.node_inertia, s.shapes), st,
                       (st.node_position @ P.T, jnp.einsum("ab,kbc,dc->kad", P, st.node_inertia, P), shapes))


def _q(value, field, unit):
    from stariss_jax.sim.case import CaseError
    from stariss_jax.units import UnitError, quantity_to_si

    try:
        return np.asarray(quantity_to_si(value, field, unit), dtype=float)
    except UnitError as exc:
        raise CaseError(str(exc)) from exc


def _check_keys(table, known, field):
    from stariss_jax.sim.case import CaseError

    for k in table:
        if k not in known:
            raise CaseError(f"field '{field}.{k}': unknown key (known: {sorted(known)})")


def appendage_from_structure(path, n_modes, frame, damping=0.0):
    """Cantilever modal data of an appendage FE model (a structure TOML, its root fixed) and the structure:
    ``(AppendageModes rotated by frame (3, 3) appendage structure -> node axes, ModalResult, Structure)``."""
    from stariss_jax.structures import export, io, modal

    s, _ = io.load_structure(path)
    res = eqx.filter_jit(modal.modal_analysis)(s, n_modes=n_modes)
    app = export.appendage_modal_data(s, res, damping=damping)
    return app, res, s


def geometric_basis_node(s, res, frame, point):
    """(6, N, N) modal geometric stiffness per unit spin tensor in NODE-frame coefficients, for an appendage whose
    structure axes map to the node frame by ``frame`` (3, 3), spinning about an axis through ``point`` (3,)
    (appendage structure coordinates)."""
    from stariss_jax.structures import spin_stiffening as sp

    g = eqx.filter_jit(sp.modal_geometric_stiffness)(s, res.full_shapes, jnp.asarray(point))
    return g.basis_in(frame)  # node-frame w -> structure-axes w


def station_geometric_basis(s, st: ms.StationModesParams, P, centre, attached=None):
    """(6, N, N) modal geometric stiffness of the station's own steady-spin pre-stress per unit spin tensor,
    station-axes coefficients (``Phase3Params.station_geometric``), on the station's modes as stored.

    Args:
        s: the station's free-free FE model (its structure axes and origin; node rows = the modal data's rows).
        st: the station modal data in station axes about its reference point (``_rotate_station`` applied).
        P: (3, 3) structure axes -> station axes (``Z_TO_X`` or the identity).
        centre: (3,) [m] the spin point (the undeformed SYSTEM mass centre [C1]), station axes from the reference.
        attached: ``None`` or ``(node_rows (P,), mass (P,) [kg], position (P, 3) [m] station axes from the reference,
            inertia (P, 3, 3) [kg m^2] station axes)``: the appendages' undeformed lumped masses, reacted at their
            station nodes (:class:`stariss_jax.structures.free_prestress.AttachedMasses`).

    Raises:
        ValueError: the FE nodes are not the modal data's nodes (rows, positions up to the reference shift).
    """
    from stariss_jax.structures import free_prestress as fp

    P = np.asarray(P, dtype=float)
    X, q = np.asarray(s.nodes), np.asarray(st.node_position)
    if X.shape != q.shape:
        raise ValueError(f"the station FE model has {X.shape[0]} nodes, the modal data {q.shape[0]}")
    off = X - q @ P  # x_structure = P^T x_station + ref
    ref = off.mean(axis=0)
    if np.max(np.abs(off - ref)) > 1e-9 * max(1.0, np.max(np.abs(X))):
        raise ValueError("the station FE model's node positions are not the modal data's (same rows, station "
                         f"axes from the reference): largest mismatch {np.max(np.abs(off - ref)):.3e} m")
    to_fe = lambda x: np.asarray(x) @ P + ref  # noqa: E731
    sh = np.asarray(st.shapes)
    shapes = np.concatenate([np.einsum("ba,kbn->kan", P, sh[:, :3]), np.einsum("ba,kbn->kan", P, sh[:, 3:])], 1)
    att = None
    if attached is not None and len(attached[0]):
        nodes, mass, pos, J = attached
        att = fp.AttachedMasses.of(nodes, mass, to_fe(pos), np.einsum("ba,kbc,cd->kad", P, np.asarray(J), P))
    g = eqx.filter_jit(fp.modal_free_geometric_stiffness)(s, jnp.asarray(shapes), jnp.asarray(to_fe(centre)), att)
    return g.basis_in(P)


def _check_station_structure(s, st_file, field):
    """The station FE model ``s`` must be the one the modal data came from (structure axes, file coordinates):
    same node positions, the same lumped masses and inertias, and every kept shape an eigenvector of its
    ``K phi = w^2 M phi`` (relative residual 1e-6). Raises :class:`~stariss_jax.sim.case.CaseError`."""
    from stariss_jax.sim.case import CaseError
    from stariss_jax.structures import assembly as asm

    with np.load(st_file) as d:
        xyz, mass, J, shapes, omega = (d[k] for k in ("node_xyz", "node_mass", "node_inertia", "shapes", "omega"))
    X = np.asarray(s.nodes)
    if X.shape != xyz.shape or np.max(np.abs(X - xyz)) > 1e-9 * max(1.0, np.max(np.abs(xyz))):
        raise CaseError(f"field '{field}': its nodes are not the modal data's (count or positions differ)")
    m, Jf = (np.asarray(a) for a in asm.node_lumped_masses(s))
    bad_j = np.max(np.abs(Jf - J)) > 1e-9 * max(1.0, np.max(np.abs(J)))
    if np.max(np.abs(m - mass)) > 1e-9 * np.max(mass) or bad_j:
        raise CaseError(f"field '{field}': its lumped masses/inertias are not the modal data's")
    K, M = (np.asarray(a) for a in asm.assemble(s))
    Phi = shapes.reshape(X.size * 2, -1)
    r = K @ Phi - (M @ Phi) * omega**2
    scale = np.max(np.abs(K @ Phi)) + 1e-300
    if np.max(np.abs(r)) > 1e-6 * scale:
        raise CaseError(f"field '{field}': the modal data's shapes are not modes of this FE model (relative "
                        f"residual {np.max(np.abs(r)) / scale:.2e})")


def _modes_source(npz):
    """The FE model a ``modes.npz`` came from: the ``source`` of the ``modes.json`` beside it (``stariss-jax
    modes`` writes it, repository-relative, e.g. ``data/structures/artificial-g-station/model.toml``), if that file
    exists; else ``None``."""
    import json

    from stariss_jax.paths import data_dir

    meta = Path(npz).with_suffix(".json")
    if not meta.is_file():
        return None
    src = str(json.loads(meta.read_text()).get("source") or "")
    if not src:
        return None
    p = Path(src)
    tail = Path(*p.parts[1:]) if len(p.parts) > 1 and p.parts[0] == "data" else p
    for c in ((p,) if p.is_absolute() else (data_dir().parent / p, data_dir() / tail)):
        if c.is_file():
            return c
    return None


def string_slack_limit(s, axis, point) -> tuple[float, str]:
    """The spin rate [rad/s] at which the first pre-tensioned string (rod with ``tension > 0``) of the FE model
    ``s`` goes slack under the linear centrifugal pre-stress, spinning about the unit ``axis`` (3,) through
    ``point`` (3,) (structure axes and coordinates), and a sentence naming the segment; ``(inf, "")`` if none.

    The pre-stress is linear in ``Omega^2``: a string's force is ``T_0 + Omega^2 N_1`` with ``N_1`` its force at
    1 rad/s (:func:`stariss_jax.structures.gyroscopic.centrifugal_prestress`), so a string that unloads
    (``N_1 < 0``) is slack from ``Omega = sqrt(T_0 / -N_1)``. Past it the linear model gives the slack string a
    negative lateral stiffness (a real string has none): the pre-stressed stiffness of the rebuilt artificial-G
    array turns indefinite soon after (8.59 rpm slack, 9.20 rpm indefinite; verify case ``phase3-rebuilt-loads``,
    docs/phase3-complex.md), so the model's results are not valid there. Guy wires (no pre-tension) are the
    report's tension-compression members (line 4768) and are not checked.
    """
    from stariss_jax.structures import gyroscopic
    from stariss_jax.structures.spin_stiffening import string_slack_rates

    if s.rods is None or not len(s.rods.conn):
        return float("inf"), ""
    T0 = np.asarray(s.rods.tension, dtype=float)
    N1 = np.asarray(eqx.filter_jit(gyroscopic.centrifugal_prestress)(s, jnp.asarray(axis, dtype=float),
                                                                     jnp.asarray(point, dtype=float))[1]["rods"])
    rate = string_slack_rates(T0, N1)
    if not np.isfinite(rate).any():
        return float("inf"), ""
    k = int(np.argmin(rate))
    ids = np.asarray(s.node_ids)
    a, b = (int(ids[i]) for i in s.rods.conn[k])
    rpm = rate[k] * 60 / (2 * np.pi)
    return float(rate[k]), (f"string {a}-{b} (pre-tension {T0[k]:.4g} N) goes slack at {rate[k]:.6g} rad/s "
                            f"({rpm:.4g} rpm) under the linear centrifugal pre-stress")


def spin_validity(params: "Phase3Params", config: Phase3Config) -> str | None:
    """``None`` if the steady spin rate ``params.initial.spin_rate`` is below ``config.spin_limit``, else a sentence
    saying why the linear pre-stress model is not valid there (host-side, concrete values only)."""
    spin = float(np.asarray(params.initial.spin_rate))
    if not config.geometric_stiffness or spin < config.spin_limit:
        return None
    return (f"initial.spin_rate = {spin:.6g} rad/s ({spin * 60 / (2 * np.pi):.4g} rpm) is at or above the limit of "
            f"the linear pre-stress model: {config.spin_limit_reason}; its results are not valid there (set "
            f"config.geometric_stiffness=false for the report's mass-only model)")


def load_phase3_case(name_or_path):
    """Load a Phase III case file (``data/cases/phase3/<name>.toml`` or a path): ``(name, params, config, doc)``.

    Sections: ``[case]``; ``[config]`` (``dt``, ``t_end``, ``save_every``, ``wobble``, ``geometric_stiffness``,
    ``smooth``); ``[station_modes]`` (``modal_data``, ``n_modes``/``max_frequency_hz``, ``damping``,
    ``stiffness_scale``, ``reference``, ``axes`` = ``"z_to_x"`` or ``"identity"``, ``structure`` (the station's
    free-free FE model TOML the modal data came from; default: the ``source`` of the ``modes.json`` beside the
    modal data, when that file exists; ``""``: none. Its pre-stress basis ``station_geometric`` is built when
    ``geometric_stiffness`` is on; checked against the modal data)) with ``[station_modes.nodes]``
    (``crew``, ``wobble``); ``[[fixed_flex]]`` (``structure`` (an FE model TOML of the cantilevered appendage),
    ``node``, ``root``, ``frame`` (3x3, appendage structure axes -> station data axes), ``n_modes``, ``damping``,
    ``stiffness_scale``); ``[[fixed]]`` rigid (``node``, ``root``, ``mass``, ``cg``, ``inertia``); ``[wobble]``
    overrides; ``[initial]`` (``spin_rate`` e.g. ``"4 rpm"``, ``transverse_rate``); ``[disturbance]`` (optional:
    ``impulse`` + ``impulse_node``, ``jet_force`` + ``jet_node``, ``jet_start``, ``jet_duration``:
    :class:`Phase3Disturbance`). Errors name the field.
    """
    from stariss_jax.paths import cases_dir, data_dir
    from stariss_jax.sim.case import CaseError

    path = Path(name_or_path)
    if not (path.suffix == ".toml" and path.is_file()):
        path = cases_dir() / "phase3" / f"{name_or_path}.toml"
        if not path.is_file():
            names = sorted(p.stem for p in (cases_dir() / "phase3").glob("*.toml"))
            raise FileNotFoundError(f"Phase III case '{name_or_path}' is neither a file nor a built-in ({names})")
    raw = path.read_bytes()
    doc = tomllib.loads(raw.decode("utf-8"))
    _check_keys(doc, {"case", "config", "station_modes", "fixed_flex", "fixed", "wobble", "initial", "disturbance"},
                str(path.name))

    def data_path(p):
        f = Path(p)
        if not f.is_absolute():
            f = path.parent / f if (path.parent / f).exists() else data_dir() / f
        return f

    cfg = dict(doc.get("config", {}))
    _check_keys(cfg, {"dt", "t_end", "save_every", "wobble", "geometric_stiffness", "smooth"}, "config")
    dt = float(_q(cfg.get("dt", "0.005 s"), "config.dt", "s"))
    t_end = float(_q(cfg.get("t_end", "10 s"), "config.t_end", "s"))
    if not dt > 0:
        raise CaseError(f"field 'config.dt': must be positive, got {dt}")
    if not t_end > 0:
        raise CaseError(f"field 'config.t_end': must be positive, got {t_end}")
    save_every = int(cfg.get("save_every", 20))
    n_steps = max(save_every, int(round(t_end / dt)) // save_every * save_every)

    sm = dict(doc.get("station_modes") or {})
    if not sm:
        raise CaseError(f"{path}: field 'station_modes' is missing")
    nodes = dict(sm.pop("nodes", {}))
    _check_keys(sm, {"modal_data", "max_frequency_hz", "n_modes", "damping", "stiffness_scale", "reference",
                     "rigid_below_hz", "axes", "structure"}, "station_modes")
    _check_keys(nodes, {"crew", "wobble"}, "station_modes.nodes")
    if "modal_data" not in sm:
        raise CaseError("field 'station_modes.modal_data' is missing")
    f = data_path(sm["modal_data"])
    with np.load(f) as d:
        ids = tuple(int(i) for i in d["node_ids"]) if "node_ids" in d.files else tuple(range(d["node_xyz"].shape[0]))
    st = ms.station_modes_from_file(f, damping=sm.get("damping"), max_frequency_hz=sm.get("max_frequency_hz"),
                                    n_modes=sm.get("n_modes"), rigid_below_hz=sm.get("rigid_below_hz", 0.01),
                                    reference=sm.get("reference", "mass_centre"), field="station_modes.modal_data")
    axes = sm.get("axes", "z_to_x")
    if axes not in ("z_to_x", "identity"):
        raise CaseError(f"field 'station_modes.axes': {axes!r}: expected 'z_to_x' or 'identity'")
    P = np.array(Z_TO_X) if axes == "z_to_x" else np.eye(3)
    st = _rotate_station(st, P)
    st = eqx.tree_at(lambda s: s.stiffness_scale, st, jnp.asarray(float(sm.get("stiffness_scale", 1.0))))
    from stariss_jax.sim.phase2 import _node_row

    crew = tuple(_node_row(ids, k, "station_modes.nodes.crew") for k in nodes.get("crew", []))
    if "wobble" not in nodes:
        raise CaseError("field 'station_modes.nodes.wobble' is missing (the wobble damper's node)")
    wob_node = _node_row(ids, nodes["wobble"], "station_modes.nodes.wobble")

    # rigid fixed appendages
    rows = []
    for i, e in enumerate(doc.get("fixed", [])):
        fld = f"fixed[{i}]"
        _check_keys(e, {"node", "root", "mass", "cg", "inertia"}, fld)
        for k in ("node", "mass"):
            if k not in e:
                raise CaseError(f"field '{fld}.{k}' is missing")
        z3 = {"value": [0.0, 0.0, 0.0], "unit": "m"}
        rows.append((_node_row(ids, e["node"], f"{fld}.node"), P @ _q(e.get("root", z3), f"{fld}.root", "m"),
                     float(_q(e["mass"], f"{fld}.mass", "kg")), P @ _q(e.get("cg", z3), f"{fld}.cg", "m"),
                     P @ _q(e.get("inertia", {"value": np.zeros((3, 3)).tolist(), "unit": "kg*m^2"}),
                            f"{fld}.inertia", "kg*m^2").reshape(3, 3) @ P.T))
    fixed = no_fixed_appendages() if not rows else FixedAppendageParams(
        root=jnp.asarray(np.stack([r[1] for r in rows])), mass=jnp.asarray([r[2] for r in rows]),
        cg=jnp.asarray(np.stack([r[3] for r in rows])), inertia=jnp.asarray(np.stack([r[4] for r in rows])))
    fixed_nodes = tuple(r[0] for r in rows)

    # flexible fixed appendages (FE models)
    ff_rows = []
    for i, e in enumerate(doc.get("fixed_flex", [])):
        fld = f"fixed_flex[{i}]"
        _check_keys(e, {"structure", "node", "root", "frame", "n_modes", "damping", "stiffness_scale"}, fld)
        for k in ("structure", "node", "n_modes"):
            if k not in e:
                raise CaseError(f"field '{fld}.{k}' is missing")
        frame = np.asarray(e.get("frame", np.eye(3).tolist()), dtype=float)
        if frame.shape != (3, 3) or not np.allclose(frame @ frame.T, np.eye(3), atol=1e-9):
            raise CaseError(f"field '{fld}.frame': expected a 3x3 rotation matrix")
        R = P @ frame
        app, res, s = appendage_from_structure(data_path(e["structure"]), int(e["n_modes"]), R,
                                               float(e.get("damping", 0.0)))
        root = P @ _q(e.get("root", {"value": [0.0, 0.0, 0.0], "unit": "m"}), f"{fld}.root", "m")
        ff_rows.append(dict(node=_node_row(ids, e["node"], f"{fld}.node"), root=root, R=R, s=s, res=res,
                            pos=np.asarray(app.positions) @ R.T, mass=np.asarray(app.masses),
                            shapes=np.einsum("ab,kbn->kan", R, np.asarray(app.shapes)),
                            omega=np.asarray(app.omega), zeta=np.asarray(app.damping),
                            scale=float(e.get("stiffness_scale", 1.0))))
    ff = None
    if ff_rows:
        if len({r["omega"].shape[0] for r in ff_rows}) != 1 or len({r["mass"].shape[0] for r in ff_rows}) != 1:
            raise CaseError("field 'fixed_flex': every flexible fixed appendage must have the same mode and point "
                            "counts")
        ff = ms.FixedFlexParams(root=jnp.asarray(np.stack([r["root"] for r in ff_rows])),
                                point_position=jnp.asarray(np.stack([r["pos"] for r in ff_rows])),
                                point_mass=jnp.asarray(np.stack([r["mass"] for r in ff_rows])),
                                shapes=jnp.asarray(np.stack([r["shapes"] for r in ff_rows])),
                                frequency=jnp.asarray(np.stack([r["omega"] for r in ff_rows])),
                                damping=jnp.asarray(np.stack([r["zeta"] for r in ff_rows])),
                                stiffness_scale=jnp.asarray(ff_rows[0]["scale"]))
    ff_nodes = tuple(r["node"] for r in ff_rows)

    from stariss_jax.params_spec import declared
    from stariss_jax.sim.case import check_value

    # units, shapes and ranges from the param() declarations (declared once: WobbleParams, Phase3Initial)
    wob = dict(doc.get("wobble", {}))
    wspec = declared(W.WobbleParams)
    _check_keys(wob, set(wspec), "wobble")
    wvals = {}
    for k, v in wob.items():
        wvals[k] = float(_q(v, f"wobble.{k}", None if wspec[k].unit == "1" else wspec[k].unit))
        check_value(f"wobble.{k}", np.asarray(wvals[k]), wspec[k])
    wp = W.WobbleParams(**wvals)

    ini = dict(doc.get("initial", {}))
    ispec = declared(Phase3Initial)
    _check_keys(ini, set(ispec), "initial")
    if "spin_rate" not in ini:
        raise CaseError("field 'initial.spin_rate' is missing (e.g. \"4 rpm\")")
    spin = float(_q(ini["spin_rate"], "initial.spin_rate", ispec["spin_rate"].unit))
    if spin < 0:
        raise CaseError(f"field 'initial.spin_rate': must be >= 0 (spin about +X), got {spin} rad/s")
    tr = _q(ini.get("transverse_rate", {"value": [0.0, 0.0, 0.0], "unit": "rad/s"}), "initial.transverse_rate",
            ispec["transverse_rate"].unit).reshape(-1)
    if tr.shape != (3,):
        raise CaseError(f"field 'initial.transverse_rate': expected 3 components, got {tr.shape[0]}")

    J = np.asarray(st.node_inertia)
    inertia_nodes = tuple(int(k) for k in np.nonzero(np.abs(J).reshape(J.shape[0], -1).max(1) > 0)[0])
    # disturbances (units and shapes from the Phase3Disturbance declarations; nodes by the data's labels)
    dist = dict(doc.get("disturbance", {}))
    dspec = declared(Phase3Disturbance)
    _check_keys(dist, set(dspec) | {"impulse_node", "jet_node"}, "disturbance")
    dvals = {}
    for k, spec in dspec.items():
        v = dist.get(k, {"value": [0.0] * 3, "unit": spec.unit} if spec.shape == (3,) else f"0 {spec.unit}")
        arr = _q(v, f"disturbance.{k}", spec.unit).reshape(spec.shape)
        check_value(f"disturbance.{k}", arr, spec)
        dvals[k] = jnp.asarray(arr)
    disturbance = Phase3Disturbance(**dvals)
    node_of = {k: (_node_row(ids, dist[k], f"disturbance.{k}") if k in dist else None)
               for k in ("impulse_node", "jet_node")}
    if np.any(np.asarray(dvals["impulse"]) != 0) and node_of["impulse_node"] is None:
        raise CaseError("field 'disturbance.impulse_node' is missing (the node of disturbance.impulse)")
    if np.any(np.asarray(dvals["jet_force"]) != 0) and node_of["jet_node"] is None:
        raise CaseError("field 'disturbance.jet_node' is missing (the node of disturbance.jet_force)")

    config = Phase3Config(dt=dt, n_steps=n_steps, save_every=save_every, fixed_nodes=fixed_nodes,
                          fixed_flex_nodes=ff_nodes, inertia_nodes=inertia_nodes, crew_nodes=crew,
                          wobble_node=wob_node, wobble=bool(cfg.get("wobble", False)),
                          geometric_stiffness=bool(cfg.get("geometric_stiffness", True)),
                          smooth=bool(cfg.get("smooth", True)), node_ids=ids, **node_of)
    params = Phase3Params(station=st, fixed_flex=ff, fixed=fixed, wobble=wp,
                          initial=Phase3Initial(jnp.asarray(spin), jnp.asarray(tr)),
                          disturbance=disturbance if any(v is not None for v in node_of.values()) else None)
    _, c, _ = rigid_totals(params, config)  # the pre-stresses' spin point: the undeformed system mass centre [C1]
    if ff_rows and config.geometric_stiffness:
        basis = []
        for r in ff_rows:
            r_root = np.asarray(st.node_position)[r["node"]] + r["root"]
            point = r["R"].T @ (np.asarray(c) - r_root)
            basis.append(geometric_basis_node(r["s"], r["res"], r["R"], point))
            lim, why = string_slack_limit(r["s"], r["R"].T @ np.array([1.0, 0.0, 0.0]), point)
            if lim < config.spin_limit:
                config = config.replace(spin_limit=lim, spin_limit_reason=f"fixed_flex[{len(basis) - 1}]: {why}")
        params = eqx.tree_at(lambda p: p.geometric, params, jnp.stack(basis), is_leaf=lambda v: v is None)
    st_fe = data_path(sm["structure"]) if sm.get("structure") else (
        _modes_source(f) if "structure" not in sm else None)
    if st_fe is not None and config.geometric_stiffness and st.frequency.shape[0]:
        # the station's own pre-stress (free-free, inertia relief), spin about the same centre [C1]
        from stariss_jax.structures import io

        if not st_fe.is_file():
            raise CaseError(f"field 'station_modes.structure': {st_fe} is not a file")
        s_st, _ = io.load_structure(st_fe)
        _check_station_structure(s_st, f, "station_modes.structure")
        q = np.asarray(st.node_position)
        att = [[], [], [], []]
        for r in ff_rows:
            pos = q[r["node"]] + r["root"] + r["pos"]
            att[0] += [r["node"]] * len(r["mass"])
            att[1] += list(r["mass"])
            att[2] += list(pos)
            att[3] += [np.zeros((3, 3))] * len(r["mass"])
        for r in rows:
            att[0].append(r[0])
            att[1].append(r[2])
            att[2].append(q[r[0]] + r[1] + r[3])
            att[3].append(r[4])
        attached = None if not att[0] else (tuple(att[0]), np.asarray(att[1]), np.asarray(att[2]),
                                            np.asarray(att[3]))
        params = eqx.tree_at(lambda p: p.station_geometric, params,
                             station_geometric_basis(s_st, st, P, np.asarray(c), attached),
                             is_leaf=lambda v: v is None)
    name = doc.get("case", {}).get("name", path.stem)
    doc["sha256"] = hashlib.sha256(raw).hexdigest()
    return name, params, config, doc
