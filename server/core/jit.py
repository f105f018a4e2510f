"""The one place numba is configured: every kernel in the core uses `kernel`.

nopython (numba.njit), cached to disk so a warm start costs no compilation,
and nogil so the server's zenoh threads keep running while the loop steps.
fastmath stays off: determinism and IEEE semantics (NaN detection) matter
more here than the last few per cent of speed.
"""

import numba

kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")


# For the generalized-force dot products only: allowing reassociation lets the
# sums vectorize.  Results stay deterministic (same code, same order); they
# differ from the pure-Python function at round-off level.  No 'nnan'/'ninf':
# non-finite values must still propagate and be caught.
dot_kernel = numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"}, error_model="numpy")
