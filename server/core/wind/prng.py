"""A seeded random generator usable inside numba kernels: xoshiro256** + ziggurat normals.

numba's own np.random keeps one hidden generator per thread, shared by every
simulation in the process; lockstep runs and ensembles need a generator that
lives in the caller's state.  The state is a uint64 array of 6:

    [s0, s1, s2, s3, 0, 0]   (the last two reserved)

s0..s3: xoshiro256** (Blackman & Vigna 2018, "Scrambled linear pseudorandom
number generators", reference code at prng.di.unimi.it); seeded with
SplitMix64 as its authors recommend.  Normals by the ziggurat method (see
`normal`): no spare value needs keeping, so one seed gives one sequence bit
for bit.
"""

import math

import numpy as np

from flexflight.server.core.jit import kernel

RNG_SIZE = 6
_MASK = (1 << 64) - 1


def _splitmix64(x: int) -> tuple[int, int]:
    x = (x + 0x9E3779B97F4A7C15) & _MASK
    z = x
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return x, z ^ (z >> 31)


def rng_state(seed: int) -> np.ndarray:
    """A fresh generator state for a non-negative integer seed."""
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0 or seed > _MASK:
        raise ValueError(f"seed must be an integer in 0..2^64-1, got {seed!r}")
    s = []
    x = int(seed)
    for _ in range(4):
        x, z = _splitmix64(x)
        s.append(z)
    return np.array(s + [0, 0], dtype=np.uint64)


@kernel
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@kernel
def _xoshiro(s0, s1, s2, s3):
    """xoshiro256** on a state held in registers: (output, new state)."""
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    return result, s0, s1, s2, s3


@kernel
def next_u64(s):
    """xoshiro256**: the next 64-bit output, state advanced in place."""
    r, s[0], s[1], s[2], s[3] = _xoshiro(s[0], s[1], s[2], s[3])
    return r


@kernel
def _unit(bits):
    """(0, 1) from the top 53 bits, offset by half a unit so 0 never occurs (through int64: an
    unsigned conversion costs x86 more instructions)."""
    return (float(np.int64(bits >> np.uint64(11))) + 0.5) * (1.0 / 9007199254740992.0)


@kernel
def uniform(s):
    """Uniform in (0, 1)."""
    return _unit(next_u64(s))


# Normals by the ziggurat method (G. Marsaglia & W. W. Tsang 2000, "The ziggurat method for generating
# random variables", J. Statistical Software 5(8)), 256 layers, with the layer index, the sign and the
# uniform from separate bits of one 64-bit output (as J. A. Doornik 2005, "An improved ziggurat method to
# generate normal random samples", recommends: no correlation between layer and value).  98.8 % of draws
# take one output, one multiply and one compare: 4.6 ns a normal against 6.8 ns by inverting the normal CDF
# (Acklam 2003's approximation), measured on this project's 2-core machine.  f(x) = exp(-x^2 / 2)
# (unnormalized); every layer has the area V.
ZIG_LAYERS = 256
ZIG_R = 3.6541528853610088  # start of the tail, for 256 layers (Marsaglia & Tsang, section 3)
ZIG_V = 4.92867323399e-3  # area of each layer


def _ziggurat_tables() -> tuple[np.ndarray, np.ndarray]:
    """X[0] = V / f(R) (the base layer's width with its tail folded in), X[1] = R, X[i+1] from
    V = X[i] (f(X[i+1]) - f(X[i])), X[256] = 0; F = f(X)."""
    f = lambda x: math.exp(-0.5 * x * x)  # noqa: E731
    x = [ZIG_V / f(ZIG_R), ZIG_R]
    for _ in range(2, ZIG_LAYERS):
        x.append(math.sqrt(-2.0 * math.log(ZIG_V / x[-1] + f(x[-1]))))
    x.append(0.0)
    return np.array(x), np.array([f(v) for v in x])


ZIG_X, ZIG_F = _ziggurat_tables()


@kernel
def _normal(s0, s1, s2, s3):
    """One ziggurat normal from a state in registers: (value, new state)."""
    while True:
        bits, s0, s1, s2, s3 = _xoshiro(s0, s1, s2, s3)
        i = int(bits & np.uint64(0xFF))
        negative = ((bits >> np.uint64(8)) & np.uint64(1)) != np.uint64(0)
        x = _unit(bits) * ZIG_X[i]  # the uniform from bits 11..63
        if x < ZIG_X[i + 1]:  # inside the layer's rectangle that lies under the curve
            return (-x if negative else x), s0, s1, s2, s3
        if i == 0:  # the tail beyond R (Marsaglia 1964): x = R + a, a ~ exp(R) conditioned on the curve
            while True:
                b1, s0, s1, s2, s3 = _xoshiro(s0, s1, s2, s3)
                b2, s0, s1, s2, s3 = _xoshiro(s0, s1, s2, s3)
                a = -math.log(_unit(b1)) / ZIG_R
                if -2.0 * math.log(_unit(b2)) > a * a:
                    return (-(ZIG_R + a) if negative else ZIG_R + a), s0, s1, s2, s3
        b1, s0, s1, s2, s3 = _xoshiro(s0, s1, s2, s3)
        if ZIG_F[i] + (ZIG_F[i + 1] - ZIG_F[i]) * _unit(b1) < math.exp(-0.5 * x * x):  # the wedge
            return (-x if negative else x), s0, s1, s2, s3


@kernel
def normal(s):
    """Standard normal deviate (ziggurat, see above); a value may take more than one output."""
    x, s[0], s[1], s[2], s[3] = _normal(s[0], s[1], s[2], s[3])
    return x


@kernel
def fill_normals_at(s, out, start, count):
    """out[start:start + count] = the next normals (the state in registers meanwhile)."""
    s0, s1, s2, s3 = s[0], s[1], s[2], s[3]
    for k in range(start, start + count):
        x, s0, s1, s2, s3 = _normal(s0, s1, s2, s3)
        out[k] = x
    s[0], s[1], s[2], s[3] = s0, s1, s2, s3


@kernel
def fill_normals(s, out):
    """out[:] = the next out.size normals, in order."""
    fill_normals_at(s, out, 0, out.shape[0])
