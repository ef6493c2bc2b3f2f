"""The ``fast`` extra's numba kernels (cached, compiled on first use, never at import):
the native vector env's whole step and the task draws' view prefilter."""
