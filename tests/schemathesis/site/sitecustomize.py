"""Loaded by the Schemathesis process that contract.py starts (PYTHONPATH points here).

CPython 3.11 keeps the AST constructor's recursion depth in interpreter-wide state, so two threads
in `ast.parse` at once can corrupt it and fail with "SystemError: AST constructor recursion depth
mismatch" (cpython gh-106905; Python 3.12 keeps it per call). Schemathesis' workers are threads,
and Hypothesis parses source files to describe lambdas, so a run under load could stop on that
error with no fault in the API. One lock around `ast.parse` takes the race away; parsing is rare
(Hypothesis caches each file's tree), so it costs nothing measurable.
"""

import ast
import sys
import threading

if sys.version_info < (3, 12):
    _parse = ast.parse
    _lock = threading.Lock()

    def _parse_one_at_a_time(*args, **kwargs):
        with _lock:
            return _parse(*args, **kwargs)

    ast.parse = _parse_one_at_a_time
