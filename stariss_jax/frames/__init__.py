"""Frames and rotations of the report (section 4.1.1); see :mod:`stariss_jax.frames.rotations`."""

from stariss_jax.frames.rotations import (  # noqa: F401
    dcm_from_quat,
    dcm_station_from_rtn,
    euler_from_dcm_station_rtn,
    quat_derivative,
    quat_from_dcm,
    rot1,
    rot2,
    rot3,
    skew,
)
