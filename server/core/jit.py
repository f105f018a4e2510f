"""The one place numba is configured: every kernel in the core uses `kernel`.

nopython (numba.njit), cached to disk so a warm start costs no compilation,
and nogil so the server's zenoh threads keep running while the loop steps.
fastmath stays off: determinism and IEEE semantics (NaN detection) matter
more here than the last few per cent of speed.

No NRT (`_nrt=False`, numba's switch for compiling without its reference-
counting runtime).  With it, every array that enters a compiled function --
each field of CoreParams and Workspace, each view -- costs an atomic
increment and decrement per call; that was more than half of an RK4 step
(2.2 us -> 0.9 us for the B-1).  The price is that kernels cannot allocate
(np.zeros & co. fail to compile, which enforces "no allocation per step")
and must not return arrays to Python: views made in compiled code would box
as their parent array.  Every kernel here returns scalars or tuples of them.
"""

import numba

kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy", _nrt=False)


# For the generalized-force dot products only: allowing reassociation lets the
# sums vectorize.  Results stay deterministic (same code, same order); they
# differ from the pure-Python function at round-off level.  No 'nnan'/'ninf':
# non-finite values must still propagate and be caught.
dot_kernel = numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"}, error_model="numpy", _nrt=False)
