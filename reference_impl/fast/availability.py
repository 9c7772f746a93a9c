"""Whether the optional compiled kernels can run here, and the error when they cannot."""

from __future__ import annotations

import importlib


class FastPathUnavailable(RuntimeError):
    """A fast path that cannot run here; str(exc) is what a results table prints,
    e.g. "not installed: numba"."""


def numba_kernels():
    """The module of compiled kernels (reference_impl.fast.kernels_numba), importing numba.

    Raises FastPathUnavailable("not installed: numba") when numba cannot be imported;
    any other import error is a bug and propagates as it is.
    """
    try:
        importlib.import_module("numba")  # first: the kernel modules may already be imported
        return importlib.import_module(".kernels_numba", __package__)
    except ModuleNotFoundError as exc:
        if exc.name is not None and exc.name.split(".")[0] in ("numba", "llvmlite"):
            raise FastPathUnavailable("not installed: numba") from exc
        raise


def numba_status() -> str:
    """"" when the compiled kernels import, else the reason ("not installed: numba")."""
    try:
        numba_kernels()
    except FastPathUnavailable as exc:
        return str(exc)
    return ""
