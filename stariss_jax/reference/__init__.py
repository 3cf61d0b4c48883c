"""NumPy/SciPy reference implementations, written in the report's notation. This package never imports JAX."""
