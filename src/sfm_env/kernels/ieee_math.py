"""Elementary functions from IEEE-754 basic operations only: the same bits on every CPU.

IEEE-754 rounds ``+ - * /``, ``sqrt``, ``floor`` and the int/float conversions correctly, so a
kernel made of them alone (and compiled without fast-math: :mod:`.geometry`) gives the same result
everywhere. ``exp``, ``expm1``, ``sin`` and ``cos`` are not basic operations: the C library's are
specified to about an ulp only, and the one that runs depends on the machine (glibc picks an FMA
variant at run time where the CPU has FMA; numpy dispatches its own AVX2 / AVX-512 loops; numba
calls SVML where it is installed). A trajectory that went through them could differ in the last
bit from one CPU to the next, and a crowd turns the last bit into a different evacuation. Every
function here is a fixed sequence of basic operations instead:

* :func:`exp` - ``exp(x) = exp(k/32) exp(r)``, ``k = floor(32 x)``, from a table of ``exp(k/32)``
  and the Taylor polynomial of ``exp(r)``, ``0 <= r < 1/32`` (the reduction is exact); at most
  3 ulp from the exact value (measured against 40-digit decimal arithmetic in the tests);
* :func:`expm1` - ``exp(x) - 1`` without the cancellation near 0 (Taylor series for |x| < 1/2),
  at most 5 ulp;
* :func:`cos_sin` - Cody-Waite reduction by pi/2 (fdlibm's three-part constant) and fdlibm's
  polynomials on [-pi/4, pi/4]; within 2 ulp for |x| < 2^19 pi/2 (headings), deterministic beyond;
* :func:`tanh`, :func:`sigmoid` - from :func:`expm1` / :func:`exp`.

The table is computed at import with Python's :mod:`decimal` (software arithmetic, the same on
every machine), never with a platform ``exp``. The array forms (``*_of``) are for the Python-side
code a trajectory depends on (desire headings, policies).
"""
from __future__ import annotations

import decimal
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

_EXP_STEPS = 32  # table points per unit of the argument (a power of 2: the reduction is exact)
_EXP_LOW = -746.0  # exp underflows to 0 below ~-745.13 ...
_EXP_HIGH = 710.0  # ... and overflows to inf above ~709.78
_EXP_OFFSET = int(-_EXP_LOW * _EXP_STEPS)
_EXP_SCALE = float(_EXP_STEPS)


def _exp_table() -> np.ndarray:
    """``exp(k/32)`` for ``k/32`` in [-746, 711): each the product of ``exp(n)`` and ``exp(j/32)``
    (k = 32 n + j), both correctly rounded from 28-digit decimal arithmetic (within 2 ulp of
    exp(k/32); 1,489 decimal exponentials, ~30 ms instead of ~1 s for all 46,594)."""
    context = decimal.Context(prec=28)
    whole = np.array([float(context.exp(decimal.Decimal(n))) for n in range(int(_EXP_LOW), int(_EXP_HIGH) + 1)])
    parts = np.array([float(context.exp(context.divide(decimal.Decimal(j), _EXP_STEPS))) for j in range(_EXP_STEPS)])
    with np.errstate(over="ignore"):
        return (whole[:, None] * parts[None, :]).ravel()


_EXP_TABLE = _exp_table()
_EXP_K_MAX = _EXP_TABLE.shape[0] - 2 - _EXP_OFFSET
#: 1/n! for the Taylor polynomials (each one IEEE division: the same everywhere)
_INVERSE_FACTORIAL = tuple(1.0 / math.factorial(n) for n in range(18))
_F2, _F3, _F4, _F5, _F6, _F7, _F8 = _INVERSE_FACTORIAL[2:9]
_F9, _F10, _F11, _F12, _F13, _F14, _F15, _F16, _F17 = _INVERSE_FACTORIAL[9:18]


@intrinsic
def fma(typingctx, a, b, c):
    """``a b + c`` rounded once (IEEE-754's fused multiply-add, a basic operation: correctly rounded,
    so the same bits everywhere): one instruction where the CPU has FMA (x86-64 since Haswell /
    Piledriver, every ARM64), the C library's ``fma`` elsewhere (glibc, musl, macOS and the current
    MSVC runtime round it correctly in software). Written out where it is wanted - the compiler's
    own contraction ('contract') chose by target and so changed the bits from CPU to CPU."""
    signature = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, sig, args):
        function = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3), "llvm.fma.f64")
        return builder.call(function, args)

    return signature, codegen


@njit(cache=True, inline="always")
def exp(x):
    """exp(x), at most 3 ulp from the exact value, branch-free so that loops calling it vectorise
    (AVX2 / AVX-512 gathers from the table): the same bits on every CPU.

    ``exp(x) = exp(k/32) exp(r)`` with ``k = floor(32 x)`` and ``r = (32 x - k)/32`` (exact), the
    first factor from a table covering exp's whole finite range, ``exp(r)``, ``0 <= r < 1/32``,
    from its Taylor polynomial of degree 7 (truncation < 3e-17) in fused multiply-adds (:func:`fma`).
    Below -746 the result is 0 (as
    exp's), above 710 inf, NaN stays NaN (the clamps are written so that a NaN passes them and
    the table index stays in range).
    """
    y = x * _EXP_SCALE
    y = _EXP_HIGH * _EXP_SCALE if y > _EXP_HIGH * _EXP_SCALE else y
    y = _EXP_LOW * _EXP_SCALE if y < _EXP_LOW * _EXP_SCALE else y
    k = min(max(int(math.floor(y)), -_EXP_OFFSET), _EXP_K_MAX)
    r = (y - k) / _EXP_SCALE
    p = fma(r, _F7, _F6)  # Horner's scheme in fused multiply-adds: 7 operations
    p = fma(p, r, _F5)
    p = fma(p, r, _F4)
    p = fma(p, r, _F3)
    p = fma(p, r, _F2)
    p = fma(p, r, 1.0)
    p = fma(p, r, 1.0)
    return _EXP_TABLE[k + _EXP_OFFSET] * p


@njit(cache=True, inline="always")
def expm1(x):
    """exp(x) - 1, accurate near 0 too: the Taylor series of degree 17 for |x| < 1/2 (truncation
    below 1e-21 relative), ``exp(x) - 1`` beyond (no cancellation there: |exp(x) - 1| > 0.39)."""
    if not abs(x) < 0.5:
        return exp(x) - 1.0 if x == x else x
    p = _F16 + x * _F17
    p = _F15 + x * p
    p = _F14 + x * p
    p = _F13 + x * p
    p = _F12 + x * p
    p = _F11 + x * p
    p = _F10 + x * p
    p = _F9 + x * p
    p = _F8 + x * p
    p = _F7 + x * p
    p = _F6 + x * p
    p = _F5 + x * p
    p = _F4 + x * p
    p = _F3 + x * p
    p = _F2 + x * p
    return x + x * x * p


# fdlibm's pi/2 in three parts (33 + 33 + 53 bits: n * part is exact for |n| < 2^20) and its
# minimax polynomials of sin and cos on [-pi/4, pi/4] (k_sin.c, k_cos.c)
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True, inline="always")
def cos_sin(x):
    """``(cos x, sin x)`` of an angle x [rad]: x reduced to ``r = x - n pi/2``, |r| <= pi/4
    (Cody-Waite, fdlibm's three-part pi/2: exact products for |n| < 2^20), then fdlibm's
    polynomials, the quadrant ``n mod 4`` choosing signs and order. NaN and inf give NaN."""
    if not abs(x) < math.inf:
        return math.nan, math.nan
    n = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    s = r + (z * r) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - (0.5 * z - z * (z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))))
    quadrant = int(n - 4.0 * math.floor(n * 0.25))
    if quadrant == 0:
        return c, s
    if quadrant == 1:
        return -s, c
    if quadrant == 2:
        return -c, -s
    return s, -c


@njit(cache=True, inline="always")
def tanh(x):
    """tanh(x) = expm1(2x) / (expm1(2x) + 2) (+-1 for |x| > 20, where it rounds to +-1 anyway)."""
    if x > 20.0:
        return 1.0
    if x < -20.0:
        return -1.0
    e = expm1(2.0 * x)
    return e / (e + 2.0)


@njit(cache=True, inline="always")
def sigmoid(x):
    """The logistic function ``1 / (1 + exp(-x))``."""
    return 1.0 / (1.0 + exp(-x))


# ---------------------------------------------------------------------------- array forms (Python side)
@njit(cache=True)
def _exp_rows(x, out):
    for i in range(x.shape[0]):
        out[i] = exp(x[i])


@njit(cache=True)
def _tanh_rows(x, out):
    for i in range(x.shape[0]):
        out[i] = tanh(x[i])


@njit(cache=True)
def _sigmoid_rows(x, out):
    for i in range(x.shape[0]):
        out[i] = sigmoid(x[i])


@njit(cache=True)
def _cos_sin_rows(x, out_cos, out_sin):
    for i in range(x.shape[0]):
        out_cos[i], out_sin[i] = cos_sin(x[i])


def _apply(kernel, values) -> np.ndarray:
    x = np.ascontiguousarray(values, dtype=np.float64)
    out = np.empty_like(x)
    kernel(x.reshape(-1), out.reshape(-1))
    return out


def exp_of(values) -> np.ndarray:
    """:func:`exp` elementwise (a float64 array of the input's shape)."""
    return _apply(_exp_rows, values)


def tanh_of(values) -> np.ndarray:
    """:func:`tanh` elementwise."""
    return _apply(_tanh_rows, values)


def sigmoid_of(values) -> np.ndarray:
    """:func:`sigmoid` elementwise."""
    return _apply(_sigmoid_rows, values)


def cos_sin_of(angles, out_cos: np.ndarray | None = None, out_sin: np.ndarray | None = None):
    """:func:`cos_sin` elementwise: ``(cos, sin)`` float64 arrays of the angles' shape [rad], written
    into ``out_cos`` / ``out_sin`` when given (contiguous float64 of that shape)."""
    x = np.ascontiguousarray(angles, dtype=np.float64)
    out_cos = np.empty_like(x) if out_cos is None else out_cos
    out_sin = np.empty_like(x) if out_sin is None else out_sin
    _cos_sin_rows(x.reshape(-1), out_cos.reshape(-1), out_sin.reshape(-1))
    return out_cos, out_sin


def norm_of(x, y) -> np.ndarray:
    """``sqrt(x^2 + y^2)`` elementwise from basic operations (numpy's ``hypot`` is the C library's)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    return np.sqrt(x * x + y * y)


def dot_of(matrix, vector) -> np.ndarray:
    """``matrix @ vector`` summed in a fixed order, column by column (numpy's ``@`` calls BLAS,
    whose kernels - and so whose last bits - depend on the CPU)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    vector = np.asarray(vector, dtype=np.float64)
    total = np.zeros(matrix.shape[:-1])
    for k in range(matrix.shape[-1]):
        total = total + matrix[..., k] * vector[k]
    return total
