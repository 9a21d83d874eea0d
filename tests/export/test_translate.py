"""The Python-to-C translator on kernels of its own: every construct of the subset, compiled.

Independent of the controller: small numba kernels use each construct the translator accepts
(tuple returns and ``_`` targets, ``a.shape[0]``, ``range(start, stop)``, integer division by
``/``, annotated assignment, chained comparisons, ``and``/``or``/``not``, ``x if c else y``,
``elif``, augmented assignment, writes to an array parameter, ``abs``, ``float``,
``np.exp/cos/sin/sqrt``). The C is compiled with the strict flags and must give the numba
kernel's result bit for bit on random inputs, so a future change of the law that uses these
constructs is translated faithfully.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from bionic_reflex.export.c_export import MATH_PRELUDE
from bionic_reflex.export.native import STRICT_FLAGS
from bionic_reflex.export.translate import ARRAY, BOOL, REAL, TranslationError, Translator

# One worker runs this module (pyproject: --dist loadgroup): its module fixtures are made once.
pytestmark = [
    pytest.mark.skipif(shutil.which("cc") is None, reason="no system C compiler"),
    pytest.mark.xdist_group("translate"),
]


@njit
def _pair(a, b):
    """Sum and difference."""
    return a + b, a - b


@njit
def _count_above(values, threshold):
    """How many values exceed threshold."""
    n = values.shape[0]
    count = 0
    for i in range(n):
        if values[i] > threshold:
            count += 1
    return count


@njit
def _kernel(values, out, x, y, flag):
    """Every construct of the subset at once."""
    s, _ = _pair(x, y)
    k = _count_above(values, x)
    half: float = k / 2  # an annotated assignment is a plain one in C
    m = 0.0
    for i in range(1, values.shape[0]):
        m += values[i] * values[i - 1]
    sign = -1.0 if flag else 1.0
    inside = 0.0 <= x < 1.0 and not flag
    if inside:
        m = m * 2.0
    elif x > 5.0 or y < -5.0:
        m = -m
    else:
        m -= abs(y) / 3.0
    out[0] = s
    out[1] = half
    out[2] = m
    return np.exp(-abs(x)) * sign + np.cos(y) - np.sin(x) * np.sqrt(abs(y)) + float(k)


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    translator = Translator()
    kernel = translator.add(
        _kernel, {"values": ARRAY, "out": ARRAY, "x": REAL, "y": REAL, "flag": BOOL}
    )
    assert kernel.mutable == {"out"}
    assert kernel.needs_length == {"values"}
    source = "\n".join(
        [
            "#include <math.h>",
            "typedef double bionic_reflex_real;",
            *MATH_PRELUDE,
            translator.emit(),
            "double entry(const double *values, int n, double *out, double x, double y, int flag);",
            "double entry(const double *values, int n, double *out, double x, double y, int flag)",
            "{",
            f"    return {kernel.c_name}(values, n, out, x, y, flag);",
            "}",
            "",
        ]
    )
    directory = tmp_path_factory.mktemp("translate")
    (directory / "k.c").write_text(source)
    lib_path = directory / "libk.so"
    subprocess.run(
        ["cc", *STRICT_FLAGS, "-O2", "-fPIC", "-shared", "-o", str(lib_path), "k.c", "-lm"],
        check=True,
        cwd=directory,
    )
    lib = ctypes.CDLL(str(lib_path))
    entry = lib.entry
    entry.argtypes = [
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_void_p,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_int,
    ]
    entry.restype = ctypes.c_double
    return entry


@settings(max_examples=100, deadline=None)
@given(
    values=st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=8),
    x=st.floats(-8.0, 8.0),
    y=st.floats(-8.0, 8.0),
    flag=st.booleans(),
)
def test_translated_kernel_equals_numba_bit_for_bit(compiled, values, x, y, flag):
    """C result and array writes equal the numba kernel's exactly (double)."""
    arr = np.array(values)
    out_py = np.zeros(3)
    out_c = np.zeros(3)
    expected = _kernel(arr, out_py, x, y, flag)
    got = compiled(arr.ctypes.data, arr.size, out_c.ctypes.data, x, y, int(flag))
    assert got == expected or (np.isnan(got) and np.isnan(expected))
    assert np.array_equal(out_c, out_py)


def _mixes_types(x):
    flag = x > 0.0
    flag = 0.5
    return flag


def _annotated_mix(x):
    flag: bool = x > 0.0
    count: int  # noqa: F842 - a bare annotation, which declares nothing
    flag = 0.5
    return flag


def _two_shapes(x):
    if x > 0.0:
        return x, x
    return x


def _while_loop(x):
    while x > 1.0:
        x = x / 2.0
    return x


@pytest.mark.parametrize("func", [_two_shapes, _while_loop])
def test_translator_refuses_what_it_cannot_keep_exact(func):
    """Returns of different shapes and while loops are refused, naming the function."""
    with pytest.raises(TranslationError, match=func.__name__):
        Translator().add(func, {"x": REAL})


def test_a_bool_that_becomes_real_is_typed_real():
    """Type inference joins bool < int < real, so a reassigned flag is a C real."""
    kernel = Translator().add(_mixes_types, {"x": REAL})
    assert kernel.local_types == {"flag": REAL}
    # An annotation does not fix the C type (inference does), and a bare one declares nothing.
    kernel = Translator().add(_annotated_mix, {"x": REAL})
    assert kernel.local_types == {"flag": REAL}
