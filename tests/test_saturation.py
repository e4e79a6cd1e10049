"""Registry contract of scararepro.core.saturation: every entry obeys the same properties."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scararepro.core import contracts, saturation
from scararepro.core.saturation import SATURATIONS, register

NAMES = sorted(SATURATIONS)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=200, deadline=None)
@given(x=finite)
def test_odd_and_bounded(name, x):
    s = SATURATIONS[name]
    y = float(s(np.array(x)))
    assert np.isfinite(y), f"{name}({x!r}) = {y}"
    assert abs(y) <= 1.0, f"|{name}({x!r})| = {abs(y)} > 1"
    assert float(s(np.array(-x))) == -y, f"{name} is not odd at {x!r}"


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=200, deadline=None)
@given(x=finite, y=finite)
def test_monotone_non_decreasing(name, x, y):
    s = SATURATIONS[name]
    lo, hi = min(x, y), max(x, y)
    assert float(s(np.array(lo))) <= float(s(np.array(hi)))


@pytest.mark.parametrize("name", NAMES)
def test_unit_slope_at_zero(name):
    # s(h) / h -> s'(0) = 1, with |s(h)/h - 1| <= C h / 2 for |s''| <= C near 0 (and = h
    # for a kink in s' at 0, as x / (1 + |x|)): contracts.SLOPE_TOL at contracts.SLOPE_H
    s = SATURATIONS[name]
    for h in (contracts.SLOPE_H, -contracts.SLOPE_H):
        assert float(s(np.array(h))) / h == pytest.approx(1.0, abs=contracts.SLOPE_TOL)


@pytest.mark.parametrize("name", NAMES)
def test_large_and_infinite_inputs(name):
    s = SATURATIONS[name]
    x = np.array([1e154, 1e155, contracts.LIMIT_X, np.finfo(float).max, np.inf])
    for sign in (1.0, -1.0):
        y = s(sign * x)
        assert np.all(np.isfinite(y)), f"{name}: {y}"
        np.testing.assert_allclose(
            y, sign, atol=contracts.LIMIT_TOL, err_msg=f"{name} does not tend to +-1"
        )


@pytest.mark.parametrize("name", NAMES)
def test_every_entry_passes_the_registry_contract(name):
    """The contract the plugin loader applies to a plugin's saturation (core/contracts.py)."""
    contracts.check_saturation(SATURATIONS[name])


@pytest.mark.parametrize("name", NAMES)
def test_vectorised_shape(name):
    x = np.linspace(-5, 5, 12).reshape(3, 2, 2)
    y = SATURATIONS[name](x)
    assert y.shape == x.shape
    np.testing.assert_array_equal(y.ravel(), [SATURATIONS[name](np.array(v)) for v in x.ravel()])


@settings(max_examples=300, deadline=None)
@given(x=st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_sin_atan_closed_forms(x):
    # eq. (12): sin(atan x) = x / sqrt(1 + x^2); each form is within a few ulps of the
    # exact value, so they agree to 1e-15 times the scale |y| (plus a tiny absolute floor).
    y = float(saturation.sin_atan(np.array(x)))
    scale = max(abs(y), 1e-300)
    assert abs(y - x / np.sqrt(1.0 + x * x)) <= 1e-15 * scale + 1e-300
    assert abs(y - np.sin(np.arctan(x))) <= 1e-15 * scale + 1e-300


def test_register_refuses_duplicates_and_adds_new_entries():
    with pytest.raises(ValueError, match="already registered"):
        register("tanh", np.tanh)
    assert SATURATIONS["tanh"].fn is np.tanh
    try:
        entry = register("_test_sat", saturation.sat, "test entry")
        assert SATURATIONS["_test_sat"] is entry and entry.fn is saturation.sat
        assert entry.scalar is None and entry.code == len(SATURATIONS) - 1
        assert saturation.DESCRIPTIONS["_test_sat"] == "test entry"
    finally:
        SATURATIONS.pop("_test_sat", None)


def test_register_derives_the_numpy_form_from_the_scalar_one():
    try:
        entry = register("_test_soft", scalar=lambda x: x / (1.0 + abs(x)))
        np.testing.assert_array_equal(entry(np.array([-1.0, 0.0, 3.0])), [-0.5, 0.0, 0.75])
    finally:
        SATURATIONS.pop("_test_soft", None)
    with pytest.raises(ValueError, match="fn, scalar"):
        register("_test_none")


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=200, deadline=None)
@given(x=st.floats(allow_nan=False, width=64))
def test_scalar_form_equals_numpy_form(name, x):
    """The compiled engine runs ``scalar``, the reference ``fn``: the same to 2 ulp (numpy's
    SIMD ``tanh`` and libm's differ by one in the last place for some x)."""
    entry = SATURATIONS[name]
    assert entry.scalar is not None
    want = float(entry(np.array(x)))
    assert abs(entry.scalar(x) - want) <= 2 * np.spacing(abs(want))


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
def test_pointwise_order_sat_tanh_sin_atan(x):
    """docs/model.md 6: for x >= 0, sat(x) >= tanh(x) >= sin(atan(x)) (the gain ordering)."""
    a = np.array(x)
    sat, tanh, sa = (float(SATURATIONS[k](a)) for k in ("sat", "tanh", "sin_atan"))
    assert sat >= tanh - 1e-15
    assert tanh >= sa - 1e-15


# --------------------------------------------------------------------------- issue 13
@pytest.mark.parametrize("name", NAMES)
def test_scalar_form_at_the_infinities(name):
    scalar = SATURATIONS[name].scalar
    assert scalar(np.inf) == 1.0 and scalar(-np.inf) == -1.0


def test_sin_atan_at_the_infinities_is_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inf / inf is replaced, not warned about
        y = saturation.sin_atan(np.array([-np.inf, np.inf]))
    np.testing.assert_array_equal(y, [-1.0, 1.0])


def test_register_keeps_name_scalar_and_the_empty_default_description():
    soft = lambda x: x / (1.0 + abs(x))  # noqa: E731
    try:
        entry = register("_test_soft", scalar=soft)
        assert entry.name == "_test_soft" and entry.scalar is soft and entry.description == ""
        # the derived numpy form declares float output: it also takes an empty array
        out = entry(np.array([]))
        assert out.shape == (0,) and out.dtype == float
    finally:
        SATURATIONS.pop("_test_soft", None)


def test_descriptions_view_lists_every_entry_and_tolerates_a_bare_function():
    assert list(saturation.DESCRIPTIONS) == list(SATURATIONS)
    assert len(saturation.DESCRIPTIONS) == len(SATURATIONS)
    try:  # an older caller's entry: a plain function, without a description
        SATURATIONS["_test_bare"] = np.tanh  # type: ignore[assignment]
        assert saturation.DESCRIPTIONS["_test_bare"] == ""
    finally:
        SATURATIONS.pop("_test_bare", None)


def test_the_built_in_saturations_keep_their_codes():
    """A saturation's code is its registry position; the benchmark's C loop switches on it
    (``SAT_<NAME>``, generated from the registry) and the engine passes it in ``ip``. The
    three built-in ones are pinned: module-level data, which mutmut does not mutate."""
    assert {n: SATURATIONS[n].code for n in ("sat", "tanh", "sin_atan")} == {
        "sat": 0, "tanh": 1, "sin_atan": 2,
    }  # fmt: skip
    assert [e.code for e in SATURATIONS.values()] == list(range(len(SATURATIONS)))
