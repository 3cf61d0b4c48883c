"""Structural preprocessing: finite elements, assembly, modal analysis (cantilever, free-free, spinning).

Differentiable JAX rebuild of the structural side of NASA CR-112145 (section 5; the 1972 team used
STARDYNE, NASTRAN and Gupta's JPL program). See ``docs/structures.md``.

Typical use::

    from stariss_jax.structures import io, modal, export
    s, spec = io.load_structure("data/structures/examples/table-6-2-cantilever.toml")
    res = modal.modal_analysis(s)                       # frequencies, mass-normalised shapes
    part = modal.participation(s, res)                  # section 5.1.1.3 participation, effective mass
    app = export.appendage_modal_data(s, res, damping=0.005)   # mass points + cantilever shapes (issue 3)

Modules: :mod:`.elements` (element matrices), :mod:`.assembly` (Structure, DOF map, BCs, condensation),
:mod:`.modal` (real modes, cluster-safe eigh, participation), :mod:`.gyroscopic` (G, K_c, complex modes),
:mod:`.io` (TOML), :mod:`.export` (simulation modal data, modes.json/npz), :mod:`.examples`,
:mod:`.report_data` (the few report numbers the verification needs), and the `stariss-jax modes` command in :mod:`stariss_jax.cli.modes`.
"""

from stariss_jax.structures.assembly import (  # noqa: F401
    Beams,
    Membranes,
    PointMasses,
    Rods,
    Springs,
    Structure,
    assemble,
    make_structure,
    reduction,
)
from stariss_jax.structures.export import AppendageModes, appendage_modal_data  # noqa: F401
from stariss_jax.structures.gyroscopic import spin_sweep, spinning_modal_analysis  # noqa: F401
from stariss_jax.structures.modal import ModalResult, modal_analysis, participation, select_modes  # noqa: F401
