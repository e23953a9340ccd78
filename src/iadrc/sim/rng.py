"""Counter-based random numbers for the simulator: a value is a function of its key.

Every random number the simulator uses is computed, not drawn: it is a pure
function of ``(seed, run, stream, k)`` (and, for a vector, of the channel), so a
run gets bit-identical noise whether it runs alone, in a batch of 1000, in
another chunk, on another thread or on another machine, and whatever else was
or was not drawn before it. Nothing is carried between calls.

Construction
------------
The generator is **Philox4x64-10** (Salmon, Moraes, Dror and Shaw, "Parallel
random numbers: as easy as 1, 2, 3", SC'11, doi:10.1145/2063384.2063405; the
Random123 library of D. E. Shaw Research; the same function is numpy's
:class:`numpy.random.Philox`). It maps a 256-bit counter ``(c0, c1, c2, c3)``
and a 128-bit key ``(k0, k1)`` to four 64-bit words by ten rounds of::

    hi0, lo0 = mulhilo(0xD2E7470EE14C6C93, c0)      # full 64 x 64 -> 128-bit product
    hi1, lo1 = mulhilo(0xCA5A826395121157, c2)
    (c0, c1, c2, c3) = (hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0)
    k0 += 0x9E3779B97F4A7C15; k1 += 0xBB67AE8584CAA73B   # between rounds (Weyl sequence)

all modulo 2**64. It passes TestU01's BigCrush for every counter/key pattern
(Salmon et al., Table 2). The tests check it bit for bit against Random123's
known-answer vectors and against numpy's Philox.

The key and counter are filled as::

    key     = (seed, stream)
    counter = (k, run, sub, 0)

``seed`` names the campaign (:func:`derive_seed`), ``stream`` the physical
source (:data:`STREAM_SENSOR_NOISE`, ...), ``run`` the run's identity (not its
position in a batch: see below), ``k`` the control step (or any time index),
and ``sub`` a sub-stream for vectors: one Philox block gives four words, so
channel ``c`` of a vector is word ``c % 4`` of sub-stream ``sub = c // 4``.
The last counter word is reserved (0).

A 64-bit word ``w`` becomes a uniform double in the open interval (0, 1) by
Random123's ``u01fixedpt<double>`` (``uniform.hpp``): ``((w >> 11) | 1) *
2**-53``, one of the 2**52 equally likely odd multiples of 2**-53, so the
result is exact, never 0, 0.5 or 1, and symmetric about 0.5 (53 significant
bits near 1; smallest value 2**-53, largest 1 - 2**-53).

Two uniforms ``u1, u2`` (words 0 and 1, or 2 and 3, of a block) give two
independent standard normals by the Box-Muller transform (Box and Muller,
Ann. Math. Statist. 29, 1958; the pairing Random123's ``boxmuller.hpp``
recommends for counter-based generators: exactly two uniforms in, two normals
out, no rejection)::

    r = sqrt(-2 ln u1);   n0 = r cos(2 pi u2);   n1 = r sin(2 pi u2)

|n| <= sqrt(2 * 53 ln 2) = 8.57 (the tail beyond 8.57 sigma, probability 1e-17,
is not produced).

Reproducibility: the integer part and the uniforms are exact IEEE arithmetic,
identical everywhere. The normals call ``log``, ``cos``, ``sin`` (and the
exactly rounded ``sqrt``), so they are bit-identical wherever numba links the
same math library (same platform and libm); they are compiled without
``fastmath`` and numba uses no SVML here.

Run identity
------------
``run`` must identify the *run*, not its index in a batch: the same run
launched alone must get the same ``run`` value it had in the batch. A batched
simulator should therefore take a per-run identifier array (``run_ids``,
default ``arange(n_runs)``), not use the prange index. Giving two runs the
same ``run`` (e.g. the same Monte-Carlo realisation for every GA candidate)
gives them the same noise: common random numbers.

Integer types
-------------
The kernels accept ``seed``, ``run``, ``stream``, ``k`` as any numba integer
(int64 or uint64) and reinterpret them as unsigned 64-bit words, with every
constant an explicit ``np.uint64`` (numba promotes mixed signed/unsigned
arithmetic to int64 or float64). A Python int is typed int64 by numba, so
seeds from :func:`derive_seed` are kept in ``[0, 2**63)``; a full 64-bit seed
can be passed as ``np.uint64``. ``run`` and ``k`` must be >= 0 (a negative
int64 is reinterpreted modulo 2**64, i.e. another valid key).
"""

from __future__ import annotations

import hashlib
import math
from typing import Any, Final

import numpy as np
from llvmlite import ir  # type: ignore[import-untyped]
from numba import njit, types
from numba.extending import intrinsic

from .. import _jitcache  # noqa: F401  (the package-wide cache stamp, before any @njit)

__all__ = [
    "STREAM_SENSOR_NOISE",
    "STREAM_BIAS_WALK",
    "STREAM_TURBULENCE",
    "STREAM_MOTOR_NOISE",
    "STREAM_SENSOR_BIAS",
    "STREAM_FAULTS",
    "STREAMS",
    "derive_seed",
    "philox4x64_10",
    "u01",
    "block",
    "uniform",
    "normal",
    "normal_pair",
    "normal4",
    "uniforms",
    "normals",
]

# --- streams ------------------------------------------------------------------
#: White measurement noise of the sensor model (:mod:`iadrc.sim.sensors`), per control step.
STREAM_SENSOR_NOISE: Final = 1
#: Increments of the sensors' random-walk biases, per control step.
STREAM_BIAS_WALK: Final = 2
#: Wind turbulence (e.g. Dryden filter inputs), per step of the turbulence model.
STREAM_TURBULENCE: Final = 3
#: Rotor / motor thrust noise, per control step.
STREAM_MOTOR_NOISE: Final = 4
#: Per-run constant ("turn-on") sensor biases, drawn once at ``k = 0``.
STREAM_SENSOR_BIAS: Final = 5
#: Random fault times and magnitudes.
STREAM_FAULTS: Final = 6

#: Name of every stream, by number (numbers are never reused: a new source gets a new number).
STREAMS: Final = {
    STREAM_SENSOR_NOISE: "sensor_noise",
    STREAM_BIAS_WALK: "bias_walk",
    STREAM_TURBULENCE: "turbulence",
    STREAM_MOTOR_NOISE: "motor_noise",
    STREAM_SENSOR_BIAS: "sensor_bias",
    STREAM_FAULTS: "faults",
}

# --- seeds --------------------------------------------------------------------

_SEED_TAG = b"iadrc.sim.rng.derive_seed/v1"


def _seed_part(part: object) -> bytes:
    """Unambiguous bytes of one part of a seed path (type tag, length, payload)."""
    if isinstance(part, bool) or not isinstance(part, int | str | np.integer):
        raise TypeError(f"a seed part must be an int or a str, not {type(part).__name__}")
    if isinstance(part, str):
        tag, payload = b"s", part.encode("utf-8")
    else:
        value = int(part)
        if value < 0:
            raise ValueError(f"an integer seed part must be >= 0, not {value}")
        tag, payload = b"i", value.to_bytes((value.bit_length() + 7) // 8 or 1, "little")
    return tag + len(payload).to_bytes(8, "little") + payload


def derive_seed(*parts: int | str) -> int:
    """A 63-bit seed derived from a path of integers and names, e.g. a campaign's.

    ``derive_seed(2024, "monte-carlo", "onboard")`` hashes the parts (BLAKE2b,
    each part encoded with its type and length, so ``(1, 23)`` and ``(12, 3)``
    differ) and keeps 63 bits, so that the seed fits numba's int64 and can be
    passed to the kernels as a plain Python int. Different paths give
    unrelated seeds; the same path gives the same seed on every machine and
    Python version.

    Parameters
    ----------
    *parts : int or str
        The path: non-negative integers (a master seed, a campaign number) and
        names (a campaign, a profile).

    Returns
    -------
    int
        A seed in ``[0, 2**63)``.

    Raises
    ------
    TypeError
        If a part is neither an int nor a str (a bool is refused).
    ValueError
        If no part is given or an integer part is negative.
    """
    if not parts:
        raise ValueError("derive_seed needs at least one part")
    h = hashlib.blake2b(_SEED_TAG, digest_size=8)
    for part in parts:
        h.update(_seed_part(part))
    return int.from_bytes(h.digest(), "little") >> 1


# --- Philox4x64-10 --------------------------------------------------------------

_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_S11 = np.uint64(11)
_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_TWO_M53 = 2.0**-53
_TWO_PI = 2.0 * math.pi
_ROUNDS = 10


def _mulhi_typer(typingctx, a, b):  # pragma: no cover - compiled
    """High 64 bits of the 128-bit product of two uint64 words (one LLVM i128 multiply).

    Numba has no 128-bit integer type; this emits ``zext`` to i128, ``mul``,
    ``lshr 64``, ``trunc`` (a single ``mul`` on x86-64, about twice as fast
    as composing the product from 32-bit halves). The low word is the plain
    wrapping product ``a * b``.
    """
    sig = types.uint64(types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        i128 = ir.IntType(128)
        p = builder.mul(builder.zext(args[0], i128), builder.zext(args[1], i128))
        return builder.trunc(builder.lshr(p, ir.Constant(i128, 64)), ir.IntType(64))

    return sig, codegen


# Any: numba's stubs type an intrinsic's call with the typing context as a parameter.
_mulhi: Any = intrinsic(_mulhi_typer)


# inlined into its callers: a call to it inside the realistic loop's inlined sensor and
# actuator stages kept numba's reference counting of their array arguments (about 8 atomic
# operations per control step, measured); the arithmetic is the same
@njit(cache=True, inline="always")
def philox4x64_10(c0, c1, c2, c3, k0, k1):  # pragma: no cover - compiled
    """Philox4x64 with 10 rounds: four random words of a counter under a key.

    Parameters
    ----------
    c0, c1, c2, c3 : uint64 (or int64, reinterpreted)
        The 256-bit counter, least significant word first.
    k0, k1 : uint64 (or int64, reinterpreted)
        The 128-bit key.

    Returns
    -------
    tuple of 4 uint64
        The output block (Random123 ``philox4x64_R(10, ctr, key)``).
    """
    x0 = np.uint64(c0)
    x1 = np.uint64(c1)
    x2 = np.uint64(c2)
    x3 = np.uint64(c3)
    y0 = np.uint64(k0)
    y1 = np.uint64(k1)
    for i in range(_ROUNDS):
        if i > 0:
            y0 = y0 + _W0
            y1 = y1 + _W1
        hi0 = _mulhi(_M0, x0)
        lo0 = _M0 * x0
        hi1 = _mulhi(_M1, x2)
        lo1 = _M1 * x2
        x0, x1, x2, x3 = hi1 ^ x1 ^ y0, lo1, hi0 ^ x3 ^ y1, lo0
    return x0, x1, x2, x3


@njit(cache=True, inline="always")
def u01(w):  # pragma: no cover - compiled
    """A 64-bit word as a uniform double in (0, 1) (Random123 ``u01fixedpt<double>``).

    Parameters
    ----------
    w : uint64
        Random word.

    Returns
    -------
    float
        ``((w >> 11) | 1) * 2**-53``: an odd multiple of 2**-53, in
        ``[2**-53, 1 - 2**-53]``, exact.
    """
    return np.float64((w >> _S11) | _ONE) * _TWO_M53


@njit(cache=True, inline="always")
def block(seed, run, stream, k, sub):  # pragma: no cover - compiled
    """The four random words of ``(seed, run, stream, k)`` in sub-stream ``sub``.

    Parameters
    ----------
    seed : int
        Campaign seed (key word 0).
    run : int
        Run identity (counter word 1), >= 0.
    stream : int
        Stream number (key word 1), one of :data:`STREAMS`.
    k : int
        Step index (counter word 0), >= 0.
    sub : int
        Sub-stream (counter word 2), >= 0: channels ``4 sub .. 4 sub + 3`` of a vector.

    Returns
    -------
    tuple of 4 uint64
    """
    return philox4x64_10(np.uint64(k), np.uint64(run), np.uint64(sub), _ZERO,
                         np.uint64(seed), np.uint64(stream))


@njit(cache=True, inline="always")
def _box_muller(wa, wb):  # pragma: no cover - compiled
    """Two independent standard normals from two random words (Box-Muller)."""
    r = math.sqrt(-2.0 * math.log(u01(wa)))
    t = _TWO_PI * u01(wb)
    return r * math.cos(t), r * math.sin(t)


@njit(cache=True)
def uniform(seed, run, stream, k):  # pragma: no cover - compiled
    """The uniform random number of ``(seed, run, stream, k)``, in (0, 1).

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`); ``run``, ``k`` >= 0.

    Returns
    -------
    float
        Word 0 of sub-stream 0 through :func:`u01`; equal to ``uniforms(...)[0]``.
    """
    w0, _, _, _ = block(seed, run, stream, k, 0)
    return u01(w0)


@njit(cache=True)
def normal(seed, run, stream, k):  # pragma: no cover - compiled
    """The standard normal random number of ``(seed, run, stream, k)``.

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`); ``run``, ``k`` >= 0.

    Returns
    -------
    float
        Box-Muller of words 0 and 1 of sub-stream 0 (the cosine branch); equal
        to ``normals(...)[0]``.
    """
    w0, w1, _, _ = block(seed, run, stream, k, 0)
    n0, _ = _box_muller(w0, w1)
    return n0


@njit(cache=True)
def normal_pair(seed, run, stream, k):  # pragma: no cover - compiled
    """Two independent standard normals of ``(seed, run, stream, k)``: channels 0 and 1.

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`).

    Returns
    -------
    tuple of 2 float
        ``normals(...)[0:2]``.
    """
    w0, w1, _, _ = block(seed, run, stream, k, 0)
    return _box_muller(w0, w1)


@njit(cache=True, inline="always")
def normal4(seed, run, stream, k, sub):  # pragma: no cover - compiled
    """Four independent standard normals: channels ``4 sub .. 4 sub + 3`` of ``normals``.

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`).
    sub : int
        Sub-stream, >= 0.

    Returns
    -------
    tuple of 4 float
        Box-Muller of words (0, 1) and (2, 3) of the block.
    """
    w0, w1, w2, w3 = block(seed, run, stream, k, sub)
    n0, n1 = _box_muller(w0, w1)
    n2, n3 = _box_muller(w2, w3)
    return n0, n1, n2, n3


@njit(cache=True)
def uniforms(seed, run, stream, k, out):  # pragma: no cover - compiled
    """Fill ``out`` with uniforms in (0, 1); channel ``c`` is word ``c % 4`` of block ``c // 4``.

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`).
    out : float64[n]
        Overwritten; channel ``c`` does not depend on ``n`` (a prefix of a
        longer fill is the same numbers).
    """
    n = out.shape[0]
    for j in range((n + 3) // 4):
        w0, w1, w2, w3 = block(seed, run, stream, k, j)
        c = 4 * j
        out[c] = u01(w0)
        if c + 1 < n:
            out[c + 1] = u01(w1)
        if c + 2 < n:
            out[c + 2] = u01(w2)
        if c + 3 < n:
            out[c + 3] = u01(w3)


@njit(cache=True)
def normals(seed, run, stream, k, out):  # pragma: no cover - compiled
    """Fill ``out`` with standard normals: channel ``c`` uses sub-stream ``c // 4``.

    Channels ``4j, 4j + 1`` are the Box-Muller pair of words 0, 1 of
    sub-stream ``j``, channels ``4j + 2, 4j + 3`` that of words 2, 3. So
    ``out[0] == normal(seed, run, stream, k)``, a channel's value does not
    depend on the length of ``out``, and a consumer that needs only channels
    4 to 7 can call :func:`normal4` with ``sub = 1``.

    Parameters
    ----------
    seed, run, stream, k : int
        The key (see :func:`block`).
    out : float64[n]
        Overwritten.
    """
    n = out.shape[0]
    for j in range((n + 3) // 4):
        n0, n1, n2, n3 = normal4(seed, run, stream, k, j)
        c = 4 * j
        out[c] = n0
        if c + 1 < n:
            out[c + 1] = n1
        if c + 2 < n:
            out[c + 2] = n2
        if c + 3 < n:
            out[c + 3] = n3
