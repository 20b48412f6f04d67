"""Numba kernels: one pair force, the neighbour list, the force sum, the time integrators.

Kernels take arrays, not objects (struct of arrays). They compile lazily on first call and are
cached on disk (``cache=True``).
"""
