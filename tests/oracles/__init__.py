"""Readable reference implementations (numpy / plain Python) of the package's compiled kernels.

Each oracle computes what a fast path in the package computes, the plain way; the tests check
the fast one against it bit for bit. Nothing in the package imports them.
"""
