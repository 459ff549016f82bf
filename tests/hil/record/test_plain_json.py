"""plain_json: the bytes the recorder wrote for jsonable()'s copy of a payload, or None when it needs converting."""

from __future__ import annotations

import json
import math

from hypothesis import given, strategies as st

from hil.record.writer import plain_json
from hil.session.metadata import jsonable

scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**70, 2**70), st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=5))
keys = st.one_of(st.text(max_size=4), st.integers(-3, 3), st.booleans(), st.none(), st.floats(-2, 2))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4), st.tuples(inner, inner),
                                                       st.dictionaries(keys, inner, max_size=4)), max_leaves=20)


@given(st.dictionaries(keys, values, max_size=6))
def test_plain_json_is_the_converted_payloads_json_or_none(payload):
    want = json.dumps(jsonable(payload), separators=(",", ":")).encode()
    got = plain_json(payload)
    assert got is None or got == want


def test_plain_values_take_the_fast_path_and_others_do_not():
    truth = {"t": 0.01, "pose": (0.1, -2.5, 3.0), "params": {"m_p": 10.0, "lambda": (1.0, 2.0)}, "stuck": (False, True),
             "duty": [1, -2]}
    assert plain_json(truth) == json.dumps(jsonable(truth), separators=(",", ":")).encode()
    assert plain_json({"x": math.nan}) is None                  # jsonable makes it null, JSON would say NaN
    assert plain_json({"x": [math.inf]}) is None
    assert plain_json({1: 2.0}) is None                          # jsonable makes the key a str
    assert plain_json({"x": {True: 1}}) is None
    assert plain_json({"x": object()}) is None
