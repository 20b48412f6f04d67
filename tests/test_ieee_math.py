"""The elementary functions every trajectory goes through (:mod:`sfm_env.kernels.ieee_math`):
accurate against 40-digit decimal arithmetic, the special values right, and built from basic
operations only (no platform exp/sin/cos in a kernel, no fast-math flag anywhere)."""
import decimal
import math
import re
from pathlib import Path

import numpy as np
import pytest

from sfm_env.kernels import ieee_math

CONTEXT = decimal.Context(prec=40)
SOURCE = Path(ieee_math.__file__).resolve().parents[1]


def _ulps(ours, exact):
    exact = np.asarray(exact, float)
    return np.abs(np.asarray(ours) - exact) / np.spacing(np.abs(exact))


def test_exp_is_within_3_ulp_over_its_whole_range():
    xs = np.concatenate([np.linspace(-708.0, 709.0, 4001), np.random.default_rng(0).uniform(-12.0, 6.0, 4000)])
    exact = [float(CONTEXT.exp(decimal.Decimal(float(x)))) for x in xs]
    assert _ulps(ieee_math.exp_of(xs), exact).max() <= 3.0


def test_exp_special_values_keep_an_unstable_step_detectable():
    exp = ieee_math.exp
    assert exp(0.0) == 1.0
    assert exp(-800.0) == 0.0 and exp(-1e300) == 0.0 and exp(-math.inf) == 0.0
    assert exp(720.0) == math.inf and exp(math.inf) == math.inf
    assert math.isnan(exp(math.nan))


def test_the_exp_table_is_the_decimal_one():
    k = np.arange(0, ieee_math._EXP_TABLE.shape[0], 97)
    exact = [float(CONTEXT.exp(CONTEXT.divide(decimal.Decimal(int(i) - ieee_math._EXP_OFFSET), ieee_math._EXP_STEPS))) for i in k]
    finite = np.isfinite(exact) & (np.array(exact) > 1e-300)
    assert _ulps(ieee_math._EXP_TABLE[k][finite], np.array(exact)[finite]).max() <= 2.0


def test_expm1_is_accurate_near_zero_and_beyond():
    xs = np.concatenate([np.linspace(-0.7, 0.7, 2001), -np.logspace(-12, 2, 500)])
    exact = [float(CONTEXT.exp(decimal.Decimal(float(x))) - 1) for x in xs]
    ours = np.array([ieee_math.expm1(x) for x in xs])
    assert _ulps(ours, exact).max() <= 5.0
    assert ieee_math.expm1(0.0) == 0.0 and ieee_math.expm1(-math.inf) == -1.0 and math.isnan(ieee_math.expm1(math.nan))


def test_cos_sin_agree_with_the_exact_values_for_headings():
    angles = np.concatenate([np.linspace(-2 * math.pi, 2 * math.pi, 4001), [0.0, math.pi / 2, -math.pi, 1e5]])
    c, s = ieee_math.cos_sin_of(angles)
    exact_c = np.cos(angles)  # within an ulp of the exact value; ours too: they differ by at most 2 ulp of 1
    exact_s = np.sin(angles)
    assert np.abs(c - exact_c).max() <= 2.3e-16 and np.abs(s - exact_s).max() <= 2.3e-16
    assert ieee_math.cos_sin(0.0) == (1.0, 0.0)
    assert all(math.isnan(v) for v in ieee_math.cos_sin(math.inf))


def test_tanh_and_sigmoid():
    xs = np.linspace(-30.0, 30.0, 3001)
    e2 = [CONTEXT.exp(2 * decimal.Decimal(float(x))) for x in xs]
    assert _ulps(ieee_math.tanh_of(xs), [float((e - 1) / (e + 1)) for e in e2]).max() <= 3.0
    sigmoid = [float(1 / (1 + CONTEXT.exp(-decimal.Decimal(float(x))))) for x in xs]
    assert _ulps(ieee_math.sigmoid_of(xs), sigmoid).max() <= 4.0
    assert ieee_math.tanh(1e-300) == 1e-300 and ieee_math.tanh(40.0) == 1.0


def test_fma_rounds_once_and_exactly():
    """The fused multiply-add the hot formulas are written with: a b + c correctly rounded (where a
    separate product would have lost the cancellation entirely)."""
    from fractions import Fraction

    from numba import njit

    @njit
    def fused(a, b, c, out):
        for i in range(a.shape[0]):
            out[i] = ieee_math.fma(a[i], b[i], c[i])

    rng = np.random.default_rng(1)
    a = rng.normal(size=2000) * 10.0 ** rng.integers(-5, 5, 2000)
    b = rng.normal(size=2000)
    c = -a * b * (1.0 + rng.normal(size=2000) * 1e-12)  # near cancellation
    out = np.empty(2000)
    fused(a, b, c, out)
    assert all(out[i] == float(Fraction(a[i]) * Fraction(b[i]) + Fraction(c[i])) for i in range(2000))


def test_dot_of_sums_in_column_order():
    rng = np.random.default_rng(3)
    m = rng.normal(size=(50, 7))
    w = rng.normal(size=7)
    expected = np.zeros(50)
    for k in range(7):
        expected = expected + m[:, k] * w[k]
    assert np.array_equal(ieee_math.dot_of(m, w), expected)
    np.testing.assert_allclose(ieee_math.dot_of(m, w), m @ w, rtol=1e-13)


def test_no_kernel_uses_fast_math_or_a_platform_transcendental():
    """A fast-math flag lets LLVM reassociate and fuse by the CPU's vector width and FMA; the C
    library's exp/sin/cos and numpy's SIMD ones differ in the last bit between CPUs."""
    offenders = []
    for path in sorted(SOURCE.rglob("*.py")):
        text = path.read_text()
        if re.search(r"fastmath", text):
            offenders.append(f"{path.name}: fastmath")
        if path.parent.name == "kernels" and path.name != "ieee_math.py":
            for name in re.findall(r"\b(?:math|np)\.(exp|expm1|log|sin|cos|tan|atan2|arctan2|hypot|power|pow|tanh)\b",
                                   text):
                offenders.append(f"{path.name}: {name}")
    assert not offenders, offenders
