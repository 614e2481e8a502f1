"""NGSolve's process settings for the small solves of a growth step: one BLAS thread, a quiet profiler.

Each step factorises a system of a few thousand unknowns. NGSolve's OpenBLAS
(the ``ngsolve_openblas`` wheel) starts a thread per core for the dense blocks of
UMFPACK, which on these sizes costs more than it gives, and on a loaded machine
far more (measured: a P3 solve at M = 64 took 0.45 s on one thread and 3–11 s
threaded, with the two cores shared). :func:`single_blas_thread` runs a block on
one thread and restores the previous count, so other NGSolve work is unaffected.
"""

from __future__ import annotations

import contextlib
import ctypes
import os

__all__ = ["single_blas_thread", "quiet_profiler"]

_LIBS = None


def _openblas_libs() -> list:
    """The OpenBLAS libraries NGSolve loaded (empty if it uses another BLAS)."""
    global _LIBS
    if _LIBS is None:
        _LIBS = []
        try:
            import ngsolve_openblas

            for path in ngsolve_openblas.get_libraries():
                if "openblas" in os.path.basename(path):
                    lib = ctypes.CDLL(path)
                    lib.openblas_get_num_threads.restype = ctypes.c_int
                    _LIBS.append(lib)
        except (ImportError, OSError, AttributeError):
            pass
    return _LIBS


@contextlib.contextmanager
def single_blas_thread():
    """Run the block with one OpenBLAS thread, then restore the previous number."""
    saved = [(lib, lib.openblas_get_num_threads()) for lib in _openblas_libs()]
    for lib, n in saved:
        if n != 1:
            lib.openblas_set_num_threads(1)
    try:
        yield
    finally:
        for lib, n in saved:
            if n != 1:
                lib.openblas_set_num_threads(n)


_QUIET = False


def quiet_profiler() -> None:
    """Silence NGSolve's "no more timer available (FESpace), reusing last one".

    Every FESpace takes a slot in NGSolve's profiler table; a run that builds a
    mesh and its spaces for each of a few thousand solves fills it, and the profiler's
    logger ("Profiler", ngcore) then warns once on stderr, even under ``--quiet``. Its
    level is set to errors only; nothing else of NGSolve's output changes.
    """
    global _QUIET
    if _QUIET:
        return
    try:
        import pyngcore

        pyngcore.SetLoggingLevel(pyngcore.LOG_LEVEL.Error, "Profiler")
    except (ImportError, AttributeError):  # another NGSolve build: nothing to silence
        pass
    _QUIET = True
