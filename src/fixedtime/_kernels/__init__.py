"""Compiled building blocks of the closed loop (Numba ``njit``).

Everything here is written in scalar / small-array style so that the same
source runs as plain Python under ``NUMBA_DISABLE_JIT=1``; the tests run both
and compare them.
"""
