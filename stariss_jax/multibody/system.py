"""The static system description: the topology of a station, its joints and its appendage stack, as data.

A :class:`System` is what changes the *shape* of the equations (counts, which frame carries which body, which joint
axes are locked, the appendage model); it is plain hashable Python, derived once from the parameter shapes and the
static configuration, and never traced. Everything numeric (masses, geometry, modal data) stays in ``Params``.

Frames and speeds (report 4.1.3; the same layout will carry Phase II's node frames)
----------------------------------------------------------------------------------
* Frame 0 is the station (its reference point is the origin). Frames ``1 .. n_joints`` are the drivers: joint
  ``J`` turns its driver about two axes (roll-parallel about the station's ``+X``, then the vane axis
  ``D_J e_z``) at the hinge point ``h_J`` fixed on the station. ``D_J`` is the joint's mirror matrix (4.1.1.5).
* Generalised speeds ``nu = (v_s, w_s, u_1 .. u_n)`` (``6 + 2 n_joints``): the reference point's inertial
  velocity and the station angular velocity (station components), then the two axis rates of each joint
  (array side). :attr:`System.speed_slices` are computed once from the joints.
* Bodies: a stack of rigid bodies (station, each driver, rigid arrays, fixed appendages), each carried by one
  frame at a root point; and a stack of flexible appendages (hybrid or synthetic modal models), each carried by a
  frame at its root. Per-body work is written for one body and ``vmap``-ped over the stack
  (:mod:`stariss_jax.multibody.kinematics`, :mod:`stariss_jax.multibody.kane`).

Adding a body is data: a fixed appendage is one more row of ``Params.fixed`` (see
:class:`stariss_jax.multibody.fixed.FixedAppendageParams`), with no code change.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: Mirror matrices D_J of the report's two drivers (4.1.1.5, line 617): driver 2 = diag(-1, 1, -1) driver 1.
REPORT_MIRRORS = ((1.0, 1.0, 1.0), (-1.0, 1.0, -1.0))


@dataclasses.dataclass(frozen=True)
class System:
    """Static topology (hashable; never traced).

    Attributes:
        joint_mirror: diagonal of each joint's mirror matrix ``D_J`` (n_joints tuples of 3 floats).
        locked: lock flag of each joint axis, joint-major ``(J0 roll, J0 vane, J1 roll, ...)`` (4.1.3.3).
        rigid_frames: carrying frame of each rigid body (0 = station, 1 + J = driver J), in stack order.
        rigid_kinds: what each rigid body is (``"station"``, ``"driver"``, ``"array"``, ``"fixed"``).
        flex_frames: carrying frame of each flexible appendage (empty for rigid arrays).
        appendage_model: ``"rigid"``, ``"hybrid"`` or ``"synthetic"`` (the arrays' model, 4.1.4).
        n_modes: cantilever modes per flexible appendage (padded to the largest).
        n_station_modes: elastic modes of a modal (flexible) station, whose modal speeds follow the rigid ones
            in ``nu`` (0: rigid station, Phase I). See :mod:`stariss_jax.multibody.modal_station`.
        node_frames: station node index (row of the modal data) of each node frame (modal station only). Frames
            are then ordered station (0), node frames (``1 .. K``), drivers (``1 + K + J``).
        joint_parent: carrying frame of each joint's hinge (empty: the station, Phase I).
        fixed_flex_frames: carrying frame of each flexible appendage fixed on the station (modal station only;
            a second flexible stack after the arrays).
    """

    joint_mirror: tuple
    locked: tuple
    rigid_frames: tuple
    rigid_kinds: tuple
    flex_frames: tuple
    appendage_model: str
    n_modes: int
    n_station_modes: int = 0
    node_frames: tuple = ()
    joint_parent: tuple = ()
    fixed_flex_frames: tuple = ()

    @property
    def n_joints(self) -> int:
        return len(self.joint_mirror)

    @property
    def n_frames(self) -> int:
        return 1 + len(self.node_frames) + self.n_joints

    @property
    def n_speeds(self) -> int:
        """Core generalised speeds: the rigid ones, then the station modal speeds (``n_station_modes``)."""
        return self.n_rigid_speeds + self.n_station_modes

    def driver_frame(self, J: int) -> int:
        """Frame index of joint ``J``'s driver."""
        return 1 + len(self.node_frames) + J

    @property
    def n_rigid_speeds(self) -> int:
        """Rigid generalised speeds ``6 + 2 n_joints``."""
        return 6 + 2 * self.n_joints

    @property
    def speed_slices(self) -> dict:
        """Offsets of the rigid speeds: ``{"v": slice, "w": slice, "joints": [slice per joint]}``."""
        return {"v": slice(0, 3), "w": slice(3, 6),
                "joints": [slice(6 + 2 * J, 8 + 2 * J) for J in range(self.n_joints)]}

    @property
    def mirrors(self) -> np.ndarray:
        """Mirror matrices ``D_J`` (n_joints, 3, 3)."""
        return np.stack([np.diag(d) for d in self.joint_mirror]) if self.joint_mirror else np.zeros((0, 3, 3))

    @property
    def free_speeds(self) -> np.ndarray:
        """Indices of the core speeds (rigid, then station modal) that are not locked."""
        locked = set(self.locked_speeds.tolist())
        return np.array([i for i in range(self.n_speeds) if i not in locked], dtype=int)

    @property
    def locked_speeds(self) -> np.ndarray:
        """Indices of the locked joint-axis speeds (their accelerations are held at zero)."""
        return np.array([6 + k for k, flag in enumerate(self.locked) if flag], dtype=int)

    @property
    def array_rows(self) -> np.ndarray:
        """Rows of the arrays in their stack: the rigid stack for rigid arrays, else the flexible stack."""
        if self.appendage_model == "rigid":
            return np.array([i for i, k in enumerate(self.rigid_kinds) if k == "array"], dtype=int)
        return np.arange(len(self.flex_frames), dtype=int)

    def __post_init__(self):
        if len(self.locked) != 2 * self.n_joints:
            raise ValueError(f"System.locked has {len(self.locked)} flags for {self.n_joints} joints (2 each)")
        for f in self.rigid_frames + self.flex_frames + self.fixed_flex_frames:
            if not 0 <= f < self.n_frames:
                raise ValueError(f"System: carrying frame {f} does not exist ({self.n_frames} frames)")


def phase1_system(locks, appendage_model: str, n_modes: int = 0, n_fixed: int = 0) -> System:
    """The report's Phase I topology: rigid station, two drivers on it, an array on each driver, and ``n_fixed``
    rigid appendages fixed on the station (0 in the report's cases).

    Args:
        locks: ((J0 roll, J0 vane), (J1 roll, J1 vane)) lock flags (``Config.locks``).
        appendage_model: ``Config.array_model``; n_modes: cantilever modes per array (0 for rigid arrays).
    """
    n_joints = len(REPORT_MIRRORS)
    rigid_frames = [0] + [1 + J for J in range(n_joints)]
    kinds = ["station"] + ["driver"] * n_joints
    flex_frames = ()
    if appendage_model == "rigid":
        rigid_frames += [1 + J for J in range(n_joints)]
        kinds += ["array"] * n_joints
    else:
        flex_frames = tuple(1 + J for J in range(n_joints))
    rigid_frames += [0] * n_fixed
    kinds += ["fixed"] * n_fixed
    return System(
        joint_mirror=REPORT_MIRRORS,
        locked=tuple(bool(x) for pair in locks for x in pair),
        rigid_frames=tuple(rigid_frames),
        rigid_kinds=tuple(kinds),
        flex_frames=flex_frames,
        appendage_model=appendage_model,
        n_modes=int(n_modes),
    )
