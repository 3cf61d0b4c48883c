"""Ready-made structures used by tests, verification cases and docs (SI units inside).

``table_6_2_cantilever()`` is the model inferred for Table 6-2 of NASA CR-112145 (lines 5127-5153): the
geometry figure is missing; the printed results are reproduced (frequencies to 1e-6, shapes to 4 digits)
by a 40 in cantilever of four equal Euler-Bernoulli elements with the beam's mass lumped as four equal
point masses ``0.01 lb-s^2/in^2 * 10 in = 0.1 lb-s^2/in`` at the four free nodes (the tip node gets a full
element's mass, not half), no rotary inertia, rotations condensed. Alternatives tried and rejected: half
mass at the tip (mode 2/1 ratio 5.88 against 6.443 printed), consistent mass (6.27-6.77), 8 elements.
"""

from __future__ import annotations

import numpy as np

from stariss_jax.structures import assembly as asm

__all__ = ["IN", "LBF", "LB_S2_PER_IN", "table_6_2_cantilever", "uniform_beam", "TABLE_6_2"]

IN = 0.0254  #: m per inch
LBF = 0.45359237 * 9.80665  #: N per pound-force
LB_S2_PER_IN = LBF / IN  #: kg per lb-s^2/in

#: Table 6-2 (lines 5127-5153): NASTRAN / GUPTA frequencies [rad/s] and 4-point shapes (point 4 = tip).
TABLE_6_2 = {
    "freq_rad_s": {"NASTRAN": [55.5349, 357.8042, 1010.5280], "GUPTA": [55.5344, 357.7820, 1009.7656]},
    "shapes": {
        "NASTRAN": [[0.0925, 0.3281, 0.6470, 1.0000], [0.5052, 1.0000, 0.5438, -0.7266],
                    [1.0000, 0.3389, -0.9724, 0.4270]],
        "GUPTA": [[0.0925, 0.3281, 0.6470, 1.0000], [-0.5052, -1.0000, -0.5438, 0.7265],
                  [1.0000, 0.3358, -0.9656, 0.4162]],
    },
    "lines": "5127-5153",
}


def uniform_beam(n_elements, length, EI, mass_per_length, *, EA=None, GJ=None, bc="cantilever", lumped=True,
                 axis=(1.0, 0.0, 0.0), ref=(0.0, 0.0, 1.0), polar_inertia_per_length=0.0, origin=(0.0, 0.0, 0.0)):
    """Uniform straight beam of ``n_elements`` equal elements along ``axis`` from ``origin``.

    Args:
        length [m], EI [N m^2] (both planes), mass_per_length [kg/m]; EA [N] and GJ [N m^2] default to
        ``1e4 EI / length^2`` (axially and torsionally stiff) unless given.
        bc: ``"cantilever"`` (node 0 clamped) or ``"free"`` (free-free).
        lumped: lumped or consistent mass.
    """
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    X = np.asarray(origin, float)[None, :] + np.linspace(0.0, length, n_elements + 1)[:, None] * ax[None, :]
    EA = 1e4 * EI / length**2 if EA is None else EA
    GJ = EI if GJ is None else GJ
    beams = asm.Beams([(i, i + 1) for i in range(n_elements)], EA=EA, EIy=EI, EIz=EI, GJ=GJ, ref=ref,
                      mass_per_length=mass_per_length, polar_inertia_per_length=polar_inertia_per_length)
    fixed = [(0, "all")] if bc == "cantilever" else []
    return asm.make_structure(X, beams=beams, fixed=fixed, lumped=lumped)


def table_6_2_cantilever(planar=True):
    """The Table 6-2 cantilever (see module docstring), SI units; node 0 is the clamped root, nodes 1-4 the
    report's points 1-4. ``planar=True`` keeps only the x-z bending DOFs (z, ry), as the 2-D model of the
    report; ``False`` keeps all six DOFs (bending in both planes gives repeated frequencies)."""
    EI = 1e7 * LBF * IN**2
    X = np.zeros((5, 3))
    X[:, 0] = np.arange(5) * 10.0 * IN
    beams = asm.Beams([(i, i + 1) for i in range(4)], EA=1e3 * EI / IN**2, EIy=EI, EIz=EI, GJ=EI)
    masses = asm.PointMasses([1, 2, 3, 4], 0.1 * LB_S2_PER_IN)
    active = {i: "z ry" for i in range(1, 5)} if planar else None
    return asm.make_structure(X, beams=beams, masses=masses, fixed=[(0, "all")], active=active,
                              node_ids=(0, 1, 2, 3, 4))
