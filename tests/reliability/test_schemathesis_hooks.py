"""The fuzzer's own checks must be able to fail: they are tested here on crafted responses."""

from types import SimpleNamespace

import pytest

from tests.reliability.schemathesis_hooks import finite_json_numbers, no_internals_in_errors, parse_finite_json

CASE = SimpleNamespace(method="POST", path="/v1/resolve")


def _response(body: bytes, status: int = 200, content_type: str = "application/json"):
    return SimpleNamespace(content=body, status_code=status, headers={"content-type": [content_type]})


@pytest.mark.parametrize("body", [b'{"dq": [NaN]}', b'{"dq": [Infinity]}', b'{"dq": [-Infinity]}', b'{"x": 1e999}',
                                  b'[1, 2, -1e400]'])
def test_non_finite_numbers_fail_the_check(body):
    with pytest.raises(AssertionError):
        finite_json_numbers(None, _response(body), CASE)
    with pytest.raises(ValueError):
        parse_finite_json(body)


def test_finite_bodies_and_non_json_pass():
    assert finite_json_numbers(None, _response(b'{"dq": [1e308, -5e-324, 0, null]}'), CASE)
    assert finite_json_numbers(None, _response(b"NaN,NaN", content_type="text/csv"), CASE) is None
    assert finite_json_numbers(None, _response(b'{"a": 1}', content_type="application/problem+json"), CASE)


@pytest.mark.parametrize("body", [b'Traceback (most recent call last):\n  File "x"', b'{"detail": "/work/main/service/app.py"}',
                                  b'{"detail": "in site-packages/pydantic"}'])
def test_internals_in_error_bodies_fail_the_check(body):
    with pytest.raises(AssertionError):
        no_internals_in_errors(None, _response(body, status=422), CASE)


def test_clean_error_bodies_and_successes_pass():
    assert no_internals_in_errors(None, _response(b'{"detail": "q[0]: Input should be a finite number"}', 422), CASE)
    assert no_internals_in_errors(None, _response(b"/work/ is fine in a 200", 200), CASE) is None
