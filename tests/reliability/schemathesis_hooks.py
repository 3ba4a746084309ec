"""Checks schemathesis adds to its own (loaded through ``SCHEMATHESIS_HOOKS`` by test_fuzz.py).

* ``finite_json_numbers``: JSON has no NaN or infinity, but a server can still emit the tokens
  ``NaN``/``Infinity`` or a literal that overflows a double (``1e999``). Every number in every
  JSON body must parse to a finite double.
* ``no_internals_in_errors``: error bodies never carry a stack trace or a server path.

It also serialises ``ast.parse`` inside the fuzzer's process on CPython 3.11 before 3.11.8: there,
two threads parsing at once can fail with "AST constructor recursion depth mismatch" (CPython
gh-106905), and schemathesis' two workers do parse at once (hypothesis reads the source of the
lambdas it describes). A crash of the fuzzer says nothing about the service.
"""

from __future__ import annotations

import ast
import json
import math
import re
import sys
import threading

import schemathesis

if sys.version_info < (3, 11, 8):
    _unlocked_parse, _parse_lock = ast.parse, threading.Lock()

    def _serialised_parse(*args, **kwargs):
        with _parse_lock:
            return _unlocked_parse(*args, **kwargs)

    ast.parse = _serialised_parse

#: What a leaked traceback or server path looks like in a body.
INTERNALS = re.compile(r"Traceback \(most recent call last\)|File \"|/work/|site-packages|\.py\b")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"number literal {text!r} is not a finite double")
    return value


def _reject_constant(name: str):
    raise ValueError(f"non-JSON constant {name} in the body")


def parse_finite_json(raw: bytes | str):
    """Decode JSON, refusing NaN/Infinity tokens and literals that overflow to infinity."""
    return json.loads(raw, parse_constant=_reject_constant, parse_float=_finite_float, parse_int=int)


def _is_json(content_type: str) -> bool:
    media = content_type.split(";", 1)[0].strip().lower()
    return media == "application/json" or media.endswith("+json")


@schemathesis.check
def finite_json_numbers(ctx, response, case):
    # schemathesis gives headers with lowercase names and a list of values each
    if not _is_json((response.headers.get("content-type") or [""])[0]):
        return None
    try:
        parse_finite_json(response.content)
    except ValueError as exc:
        raise AssertionError(f"{case.method} {case.path} answered {response.status_code} with {exc}") from None
    return True


@schemathesis.check
def no_internals_in_errors(ctx, response, case):
    if response.status_code < 400:
        return None
    match = INTERNALS.search(response.content.decode("utf-8", "replace"))
    if match:
        raise AssertionError(f"error body of {case.method} {case.path} reveals internals: {match.group(0)!r}")
    return True
