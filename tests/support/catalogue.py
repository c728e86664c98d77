"""The check every error catalogue runs on one case: ``expected`` is either
``(error type, message fragment)``, which the call must raise, or a
predicate that the call's result (a flagged result) must satisfy."""

from __future__ import annotations

import re
from typing import Any, Callable

import pytest


def check_case(name: str, call: Callable[[], Any], expected, base: type | None = None) -> None:
    """Run ``call`` and check it against ``expected`` (module docstring); a
    raised error must also be a ``base`` (the package's own hierarchy)."""
    if isinstance(expected, tuple):
        error, fragment = expected
        with pytest.raises(error, match=re.escape(fragment)) as info:
            call()
        if base is not None:
            assert isinstance(info.value, base), type(info.value)
    else:
        assert expected(call()), name
