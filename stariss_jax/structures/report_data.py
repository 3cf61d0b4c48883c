"""Small transcriptions from NASA CR-112145 used to verify the structural core (report units, as printed).

Only what the verification of this package needs; the full structural data of the report live in
``data/structures/`` (a separate effort). Line numbers refer to ``NASA-CR-112145.txt``.

Coriolis / centrifugal listings (Tables A-11, A-12, A-16, A-17) print, for the DOFs in the sequence of
Tables A-10 / A-15, three numbers per line (DOFs 1-3, 4-6, ...). Reading them against the masses shows that
the Coriolis table lists the first super-diagonal ``G[i, i+1] / Omega`` and the centrifugal table the
diagonal ``K_c[i, i] / Omega^2`` (spin about z, the structures lying in the x-y plane). Transcription
notes (OCR, not physics):

- Table A-11 (lines 5850-5893) prints 6 all-zero lines for nodes 7-8 where their 12 DOFs need 4; with two
  removed, every entry falls on the DOF of its node's mass (the listing then ends at 100-102 as printed).
- Table A-16 (lines 7111-7158) prints 13 lines of -0.25043 where nodes 1-12 need 12, and one trailing zero
  line too many; removed likewise.
"""

from __future__ import annotations

import numpy as np

__all__ = ["A9", "A11_BAND", "A12_DIAG", "A14", "A15_DOFS", "A16_BAND", "A17_DIAG", "TABLE_5_22", "band_lines"]


def band_lines(text: str) -> np.ndarray:
    """Parse listing lines (three numbers each) into a flat array of per-DOF values."""
    vals = [float(v) for line in text.strip().splitlines() for v in line.split()]
    return np.array(vals)


#: Table A-9 (lines 5764-5785) / A-10 (5825-5848): node -> (mass lb-s^2/in, x, y, z in, inertia about x
#: lb-s^2-in; the y and z inertias print "--"). Nodes 7, 8 are massless; all nodes have 6 DOFs.
A9 = {
    1: (21.578, 120.0, 492.0, 0.0, 0.0), 2: (21.578, 120.0, -492.0, 0.0, 0.0),
    3: (21.578, 120.0, 312.0, 0.0, 0.0), 4: (21.578, 120.0, -312.0, 0.0, 0.0),
    5: (21.578, 120.0, 132.0, 0.0, 0.0), 6: (21.578, 120.0, -132.0, 0.0, 0.0),
    7: (0.0, 120.0, 72.0, 0.0, 0.0), 8: (0.0, 120.0, -72.0, 0.0, 0.0),
    9: (15.382, 120.0, 0.0, 0.0, 41621.0), 10: (8.094, 60.0, 0.0, 0.0, 21886.0),
    11: (4.047, 0.0, 0.0, 0.0, 10956.0), 12: (17.814, 270.0, 0.0, 0.0, 49417.0),
    13: (15.379, 420.0, 0.0, 0.0, 41595.0), 14: (12.795, 480.0, 0.0, 0.0, 18700.0),
    15: (10.632, 552.0, 0.0, 0.0, 9350.0), 16: (25.952, 921.0, 0.0, 0.0, 20642.0),
    17: (0.01295, 1290.0, 0.0, 0.0, 10.282),
}

#: Table A-11 (lines 5850-5893), G[i, i+1] / Omega per DOF of Table A-10 (6 per node), after the fix above.
A11_BAND = band_lines(
    "\n".join(["-43.15581 0 0", "0 0 0"] * 6 + ["0 0 0"] * 4)
    + """
-30.76417 0 0
-41621.02691 0 0
-16.18755 0 0
-21885.53002 0 0
-8.09377 0 0
-10955.20496 0 0
-35.62841 0 0
-49417.88198 0 0
-30.75889 0 0
-41595.14699 0 0
-25.49926 0 0
-18699.30020 0 0
-21.26381 0 0
-9349.65010 0 0
-51.90365 0 0
-20642.29399 0 0
-0.02588 0 0
-10.28432 0 0
"""
)

#: Table A-12 (lines 5895-5937): diagonal of K_c / Omega^2.
A12_DIAG = band_lines(
    "\n".join(["-21.57791 -21.57791 0", "0 0 0"] * 6 + ["0 0 0"] * 4)
    + """
-15.38208 -15.38208 0
0 0 0
-8.09375 -8.09375 0
0 0 0
-4.04687 -4.04687 0
0 0 0
-17.81401 -17.81401 0
0 0 0
-15.37949 -15.37949 0
0 0 0
-12.79468 -12.79468 0
0 0 0
-10.63191 -10.63191 0
0 0 0
-25.95188 -25.95188 0
0 0 0
-0.01294 -0.01294 0
0 0 0
"""
)

#: Table A-14 (lines 6963-6996): node -> (mass lb-s^2/in, x, y, z in).
A14 = {
    1: (0.1252, 552.0, -130.5, 0.0), 2: (0.1252, 552.0, 130.5, 0.0), 3: (0.1252, 552.0, -58.5, 0.0),
    4: (0.1252, 552.0, 58.5, 0.0), 5: (0.1252, 804.0, -130.5, 0.0), 6: (0.1252, 804.0, 130.5, 0.0),
    7: (0.1252, 804.0, -58.5, 0.0), 8: (0.1252, 804.0, 58.5, 0.0), 9: (0.1252, 300.0, -130.5, 0.0),
    10: (0.1252, 300.0, 130.5, 0.0), 11: (0.1252, 300.0, -58.5, 0.0), 12: (0.1252, 300.0, 58.5, 0.0),
    13: (0.1394, 1056.0, -130.5, 0.0), 14: (0.1394, 1056.0, 130.5, 0.0), 15: (0.0897, 1056.0, -58.5, 0.0),
    16: (0.0897, 1056.0, 58.5, 0.0), 17: (0.8609, 48.0, -130.5, 0.0), 18: (0.8609, 48.0, 130.5, 0.0),
    19: (0.0822, 48.0, -58.5, 0.0), 20: (0.0822, 48.0, 58.5, 0.0), 21: (0.1418, 1056.0, 0.0, 0.0),
    22: (0.7873, 48.0, -369.0, 0.0), 23: (0.0, 48.0, 369.0, 0.0), 24: (0.0996, 48.0, 0.0, 0.0),
    25: (0.1383, 804.0, 0.0, 0.0), 26: (0.0, 0.0, 0.0, 0.0), 27: (0.1383, 300.0, 0.0, 0.0),
    28: (0.1383, 552.0, 0.0, 0.0),
}

#: Table A-15 (lines 7071-7109) gives only the DOF *count* per node (3, 5 or 6; node 26: 0). Which DOFs:
#: 3 = translations; 6 = all; 5 = translations + two rotations, except node 22 (the restrained inner-boom
#: extremity, 5.2.4 line 4847) whose second DOF carries no centrifugal term in Table A-17, so it is read as
#: (x, z, rx, ry, rz), y restrained. Which two rotations the other 5-DOF nodes keep is immaterial here (no
#: node inertias are given).
A15_DOFS = {
    **{k: ("x", "y", "z") for k in range(1, 13)},
    **{k: ("x", "y", "z", "rx", "ry") for k in range(13, 21)},
    21: ("x", "y", "z", "rx", "ry", "rz"), 22: ("x", "z", "rx", "ry", "rz"), 23: ("x", "y", "z"),
    24: ("x", "y", "z", "rx", "ry", "rz"), 25: ("x", "y", "z", "rx", "ry", "rz"), 26: (),
    27: ("x", "y", "z", "rx", "ry", "rz"), 28: ("x", "y", "z", "rx", "ry", "rz"),
}

#: Table A-16 (lines 7111-7158), G[i, i+1] / Omega, after removing the two duplicated lines.
A16_BAND = band_lines(
    "\n".join(["-0.25043 0 0"] * 12)
    + """
-0.27878 0 0
0 0 -0.27878
0 0 0
0 -0.17940 0
0 0 0
-0.17940 0 0
0 0 -1.72184
0 0 0
0 -1.72184 0
0 0 0
-0.16439 0 0
0 0 -0.16439
0 0 0
0 -0.28364 0
0 0 0
0 0 0
0 0 0
0 0 0
-0.19928 0 0
0 0 0
-0.27652 0 0
0 0 0
-0.27652 0 0
0 0 0
-0.27652 0 0
0 0 0
"""
)

#: Table A-17 (lines 7160-7205), K_c[i, i] / Omega^2.
A17_DIAG = band_lines(
    "\n".join(["-0.12527 -0.12527 0"] * 12)
    + """
-0.13939 -0.13939 0
0 0 -0.13939
-0.13939 0 0
0 -0.08970 -0.08970
0 0 0
-0.08970 -0.08970 0
0 0 -0.86092
-0.86092 0 0
0 -0.86092 -0.86092
0 0 0
-0.08219 -0.08219 0
0 0 -0.08219
-0.08219 0 0
0 -0.14192 -0.14192
0 0 0
0 -0.78787 0
0 0 0
0 0 0
-0.09964 -0.09964 0
0 0 0
-0.13836 -0.13836 0
0 0 0
-0.13836 -0.13836 0
0 0 0
-0.13836 -0.13836 0
0 0 0
"""
)

#: Table 5-22 (lines 4894-4915): artificial-G array, Gupta frequencies [Hz] at 0, 4, 8, 12 rpm.
#: Out-of-plane: modes 1, 2, 9, 10, 17, 18, 19; in-plane: 3, 11, 20, 28, 32.
TABLE_5_22 = {
    "rpm": [0.0, 4.0, 8.0, 12.0],
    "out_of_plane": {1: [0.1786, 0.1786, 0.1787, 0.1787], 2: [0.1977, 0.1977, 0.1977, 0.1977],
                     9: [0.5031, 0.5025, 0.5025, 0.5025], 10: [0.5142, 0.5151, 0.5151, 0.5151],
                     17: [0.7774, 0.7777, 0.7777, 0.7777], 18: [0.7912, 0.7911, 0.7911, 0.7911],
                     19: [0.9047, 0.9049, 0.9049, 0.9049]},
    "in_plane": {3: [0.3768, 0.3710, 0.3524, 0.3185], 11: [0.7010, 0.6969, 0.6881, 0.6716],
                 20: [0.9315, 0.9291, 0.9224, 0.9090], 28: [1.0544, 1.0506, 1.0454, 1.0331],
                 32: [3.8402, 3.8413, 3.8441, 3.8462]},
}
