"""Design studies, each runnable from Python (``run_study``), the command line (``stariss-jax study NAME``) and a
notebook. A study writes PNG figures, a CSV/JSON table and a markdown report (settings, convergence history,
result, checks) to its output folder, every file atomically.

Studies: ``array-stiffness`` (:mod:`.array_stiffness`), ``sensitivity-map`` (:mod:`.sensitivity_map`),
``ocs-cmg-tuning`` (:mod:`.ocs_cmg_tuning`), ``modal-monte-carlo`` (:mod:`.modal_monte_carlo`). The ``--quick``
sizes of the first three share one compiled evaluator (:mod:`stariss_jax.analysis.design`: same static
configuration, load cases, design paths and batch of 2); the Monte Carlo has its own two programs
(:mod:`stariss_jax.analysis.uncertainty`: primal samples, forward-mode gradient).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from stariss_jax.analysis.studies.common import StudySettings  # noqa: F401


@dataclasses.dataclass(frozen=True)
class Study:
    """A registered study: name, one-line description, settings class, ``run(settings, out, progress)``."""

    name: str
    description: str
    settings: type
    run: Callable


def registry() -> dict[str, Study]:
    """Every study by name."""
    from stariss_jax.analysis.studies import array_stiffness, modal_monte_carlo, ocs_cmg_tuning, sensitivity_map

    out = {}
    for mod in (array_stiffness, sensitivity_map, ocs_cmg_tuning, modal_monte_carlo):
        s = Study(mod.NAME, mod.DESCRIPTION, mod.Settings, mod.run)
        out[s.name] = s
    return out


def run_study(name: str, *, case: str | None = None, out="./stariss-study", quick: bool = False,
              sets=(), progress: bool = True) -> dict:
    """Run study ``name`` and write its outputs to ``out``; returns the result dict (also in ``result.json``).

    ``sets``: ``KEY=VALUE`` items; ``KEY`` is a field of the study's ``Settings`` (see its report), or a parameter
    path / ``config.KEY`` of the case (applied as ``stariss-jax run --set``).
    """
    reg = registry()
    if name not in reg:
        raise KeyError(f"unknown study '{name}' (one of {sorted(reg)}; `stariss-jax study --list`)")
    study = reg[name]
    settings = study.settings.make(quick=quick, case=case, sets=list(sets))
    return study.run(settings, out, progress=progress)
