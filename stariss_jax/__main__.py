"""``python -m stariss_jax`` is the ``stariss-jax`` command line."""

from stariss_jax.cli import main

raise SystemExit(main())
