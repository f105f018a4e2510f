"""The one place numba is configured: every kernel in the core uses `kernel`.

nopython (numba.njit), cached to disk so a warm start costs no compilation,
and nogil so the server's zenoh threads keep running while the loop steps.
fastmath stays off: determinism and IEEE semantics (NaN detection) matter
more here than the last few per cent of speed.
"""

import numba

kernel = numba.njit(cache=True, nogil=True, fastmath=False, error_model="numpy")
