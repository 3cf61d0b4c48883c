"""Shape aliases used in docstrings and annotations (jaxtyping)."""

from jaxtyping import Array, Float

Scalar = Float[Array, ""]
Vec3 = Float[Array, "3"]
Mat33 = Float[Array, "3 3"]
PerDriver = Float[Array, "2"]
PerDriverVec3 = Float[Array, "2 3"]
PerDriverMat33 = Float[Array, "2 3 3"]
DriverAngles = Float[Array, "2 2"]
