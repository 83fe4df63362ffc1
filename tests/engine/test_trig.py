"""csrc/hc_trig.h, the core's sin and cos: against mpmath, and its constants recomputed from first principles."""

from __future__ import annotations

import math
import re

import mpmath as mp
import numpy as np
import pytest

from analysis.engine.build import build
from analysis.engine.native import CSRC

HEADER = (CSRC / "hc_trig.h").read_text()
CDEF = "void sincos_many(long n, const double *x, double *s, double *c);"
SOURCE = """#include "hc_trig.h"
void sincos_many(long n, const double *x, double *s, double *c)
{
    for (long i = 0; i < n; ++i) s[i] = HC_SIN(x[i]), c[i] = HC_COS(x[i]);
}
"""
LIMIT = 1.0e6


@pytest.fixture(scope="module")
def kernels(tmp_path_factory):
    mod = build("trig_kernels", {"hc_trig.h": HEADER}, SOURCE, CDEF, directory=tmp_path_factory.mktemp("trig"))

    def sincos(x):
        x = np.ascontiguousarray(x, dtype=float)
        s, c = np.empty_like(x), np.empty_like(x)
        cast = mod.ffi.cast
        mod.lib.sincos_many(len(x), *(cast("double *", a.ctypes.data) for a in (x, s, c)))
        return s, c

    return sincos


def ulp_errors(values, x, fn):
    """|value - fn(x)| in units of the last place of the true value (mpmath at 40 digits)."""
    errors = []
    with mp.workdps(40):
        for v, xi in zip(values, x):
            true = fn(mp.mpf(float(xi)))
            ulp = math.ulp(float(abs(true)))
            errors.append(float(abs(mp.mpf(float(v)) - true)) / ulp)
    return np.array(errors)


def nearest_to_multiples_of_half_pi(count):
    """The ``count`` doubles below LIMIT nearest (relative to their size) to a multiple k pi/2.

    There the reduction cancels all but the last bits of x, and every bit of pi/2 it uses counts.
    Each is found exactly: k pi/2 scaled by 2^200 is an integer, and int / int rounds correctly.
    """
    scale = 200
    with mp.workdps(80):
        half_pi = int(mp.floor(mp.pi / 2 * mp.mpf(2) ** scale))
    found = []
    for k in range(1, int(LIMIT / (math.pi / 2))):
        v = k * half_pi
        d = v / (1 << scale)
        n, m = d.as_integer_ratio()  # m is a power of two, far below 2^scale here
        found.append((abs(n * ((1 << scale) // m) - v) / v, d))
    return np.array([d for _, d in sorted(found)[:count]])


def arguments(rng):
    """Where a reduction or a kernel goes wrong first: small, moderate, large, and near k pi/2."""
    near = rng.integers(1, 600_000, 1500) * (math.pi / 2) + rng.uniform(-1e-9, 1e-9, 1500)
    hardest = nearest_to_multiples_of_half_pi(1000)
    return np.concatenate(
        [
            rng.uniform(-math.pi / 4, math.pi / 4, 1500),
            rng.uniform(-10, 10, 1500),
            rng.uniform(-LIMIT, LIMIT, 20000),
            near,
            hardest,
            -hardest,
            [5e-324, 1e-300, 1e-9, math.pi / 4, np.nextafter(math.pi / 4, 1), -math.pi / 4, math.pi / 2, math.pi],
            [LIMIT * 0.999999, np.nextafter(LIMIT, 0)],
        ]
    )


def test_within_one_ulp_of_mpmath(kernels):
    x = arguments(np.random.default_rng(7))
    s, c = kernels(x)
    assert ulp_errors(s, x, mp.sin).max() < 1.0
    assert ulp_errors(c, x, mp.cos).max() < 1.0


def test_sin_keeps_the_sign_of_zero(kernels):
    s, c = kernels(np.array([-0.0, 0.0]))
    assert [math.copysign(1.0, v) for v in s] == [-1.0, 1.0] and list(c) == [1.0, 1.0]


def test_beyond_the_limit_and_non_finite_it_is_the_c_library(kernels):
    x = np.array([LIMIT, -LIMIT, 3e7, 1e300])
    s, c = kernels(x)
    assert list(s) == [math.sin(v) for v in x] and list(c) == [math.cos(v) for v in x]
    s, c = kernels(np.array([np.inf, -np.inf, np.nan]))
    assert np.isnan(s).all() and np.isnan(c).all()


def constant(name):
    return float.fromhex(re.search(rf"{name} = (-?0x[0-9a-fp.+-]+);", HEADER).group(1))


def table(name):
    body = re.search(rf"{name}\[6\] = \{{(.*?)\}};", HEADER, re.S).group(1)
    return [float.fromhex(v) for v in re.findall(r"-?0x[0-9a-fp.+-]+", body)]


def significant_bits(v):
    m, _ = math.frexp(v)
    bits = 53
    scaled = int(m * 2**53)
    while scaled % 2 == 0:
        scaled //= 2
        bits -= 1
    return bits


def test_reduction_constants_are_pi_over_two_in_33_33_33_53_bits():
    p1, p2, p3, p4 = (constant(f"HC_PIO2_{i}") for i in (1, 2, 3, 4))
    assert all(significant_bits(v) <= 33 for v in (p1, p2, p3))
    with mp.workdps(80):
        assert abs(sum(mp.mpf(v) for v in (p1, p2, p3, p4)) - mp.pi / 2) < mp.mpf(2) ** -150
        assert constant("HC_TWO_OVER_PI") == float(2 / mp.pi)
    # k P1 and k P2 exact for every quadrant count below the limit
    assert LIMIT / (math.pi / 2) < 2**20


def test_kernel_coefficients_are_the_chebyshev_interpolants():
    """Recomputed here as the header says: mpmath.chebyfit, 6 coefficients, at 50 digits, on [0, (pi/4)^2]."""
    with mp.workdps(50):
        z_max = (mp.pi / 4) ** 2

        def sin_part(z):
            return (mp.sin(mp.sqrt(z)) / mp.sqrt(z) - 1) / z if z > 0 else -mp.mpf(1) / 6

        def cos_part(z):
            return (mp.cos(mp.sqrt(z)) - 1 + z / 2) / z**2 if z > 0 else mp.mpf(1) / 24

        for name, part, bound in (("HC_SIN_S", sin_part, 1.3e-17), ("HC_COS_C", cos_part, 4.9e-19)):
            coefficients, error = mp.chebyfit(part, [0, z_max], 6, error=True)
            assert table(name) == [float(c) for c in reversed(coefficients)]
            # the truncation error the header states, relative to sin r (r z S / r) or absolute (z^2 C)
            scale = z_max if name == "HC_SIN_S" else z_max**2
            assert float(error * scale) < bound
