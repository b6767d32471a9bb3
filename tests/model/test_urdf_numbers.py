"""A URDF's numbers: every finite float as Python writes it is read exactly; anything else is one fault naming it."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gaitfix.errors import ConfigError
from gaitfix.model.urdf_numbers import UrdfFaults

FAULTS = UrdfFaults("robot.urdf")
finite = st.floats(allow_nan=False, allow_infinity=False)


@given(value=finite, spelling=st.sampled_from(["{!r}", "{:.17e}", "{:.17g}", " {!r} ", "{:+.17E}"]))
def test_every_finite_float_is_read_as_written(value, spelling):
    text = spelling.format(value)
    assert FAULTS.number("link 'a'", "mass", "value", text) == float(text)


@given(values=st.tuples(finite, finite, finite), gap=st.sampled_from([" ", "  ", "\t", "\n  "]))
def test_every_three_finite_floats_are_a_vector(values, gap):
    assert FAULTS.vector("joint 'j'", "origin", "xyz", gap.join(map(repr, values)), "0 0 0") == values


@pytest.mark.parametrize("text, reason", [
    ("nan", "not a number"), ("inf", "not a number"), ("-Infinity", "not a number"), ("2,8", "not a number"),
    ("1_0", "not a number"), ("0x10", "not a number"), ("١٢", "not a number"), ("", "not a number"),
    ("1e999", "not finite"), ("-1e400", "not finite"),
])
def test_a_non_number_is_one_fault_naming_owner_element_attribute_and_value(text, reason):
    with pytest.raises(ConfigError) as raised:
        FAULTS.number("link 'l_thigh'", "mass", "value", text)
    assert str(raised.value) == f'robot.urdf: link \'l_thigh\': <mass value="{text}">: {reason}'


@pytest.mark.parametrize("text, reason", [
    ("0 -0.28", "2 numbers, not 3"), ("0 0 0 0", "4 numbers, not 3"), ("0 0 nan", "'nan' is not a number"),
    ("0,1 0 0", "'0,1' is not a number"), ("0 1e999 0", "not finite"),
])
def test_a_bad_vector_is_one_fault_saying_why(text, reason):
    with pytest.raises(ConfigError) as raised:
        FAULTS.vector("joint 'l_knee'", "origin", "xyz", text, "0 0 0")
    assert str(raised.value) == f'robot.urdf: joint \'l_knee\': <origin xyz="{text}">: {reason}'


def test_missing_attributes_take_their_default_or_are_a_fault():
    assert FAULTS.origin("joint 'j'", None, "origin") == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match=r"<inertia> has no ixx attribute"):
        FAULTS.number("link 'a'", "inertia", "ixx", None)
    with pytest.raises(ConfigError, match=r"<box> has no size attribute"):
        FAULTS.vector("link 'a'", "box", "size", None, None)
    assert math.isfinite(FAULTS.number("link 'a'", "mass", "value", "1.7976931348623157e308"))
