"""Verification cases: reproductions of the report's results and independent checks.

Each module ``stariss_jax/verify/cases_*.py`` registers its cases with :func:`register`; they are discovered
automatically, so a new physics module only adds its own ``cases_<topic>.py``. ``stariss-jax verify`` runs them.
"""

from stariss_jax.verify.registry import Row, all_cases, register, run_cases  # noqa: F401
