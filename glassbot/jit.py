"""The one place numba is configured.

Kernels use ``@njit`` from here: compiled once and cached on disk (``$NUMBA_CACHE_DIR``, which the
Makefile and the systemd unit set). ``NUMBA_DISABLE_JIT=1`` runs the very same code as plain Python,
for debugging.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])


def njit(func: F) -> F:
    """``numba.njit(cache=True, nogil=True)``: a compiled, cached, GIL-free kernel."""
    return cast(F, numba.njit(cache=True, nogil=True)(func))
