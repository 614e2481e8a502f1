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

# The thread-count functions of an OpenBLAS, by the prefixes of its builds: NGSolve's own,
# and the scipy-openblas that numpy and scipy wheels bundle (64-bit integers in numpy's).
_SYMBOLS = [("openblas_get_num_threads", "openblas_set_num_threads"),
            ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
            ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads")]


def _thread_controls(path: str):
    """(get, set) of the OpenBLAS at `path`, or None."""
    try:
        lib = ctypes.CDLL(path)
    except OSError:
        return None
    for get, set_ in _SYMBOLS:
        if hasattr(lib, get) and hasattr(lib, set_):
            getattr(lib, get).restype = ctypes.c_int
            return getattr(lib, get), getattr(lib, set_)
    return None


def _openblas_libs() -> list:
    """(get, set) thread-count functions of the OpenBLAS libraries loaded: NGSolve's, numpy's and scipy's.

    numpy's matters to the iterative solvers (``ngslimb.fem.krylov``): their Gram–Schmidt
    products of the basis run on its BLAS, two threads by default, which on a shared machine
    made GMRES 2–3 times slower (measured at M = 256: 1.1 s of 2.3 in GMRES itself).
    """
    global _LIBS
    if _LIBS is None:
        import glob

        paths = []
        try:
            import ngsolve_openblas

            paths += [p for p in ngsolve_openblas.get_libraries() if "openblas" in os.path.basename(p)]
        except (ImportError, AttributeError):
            pass
        for module in ("numpy", "scipy"):
            try:
                root = os.path.dirname(os.path.dirname(__import__(module).__file__))
            except (ImportError, AttributeError, TypeError):
                continue
            paths += sorted(glob.glob(os.path.join(root, f"{module}.libs", "libscipy_openblas*.so*")))
        _LIBS = [c for c in map(_thread_controls, paths) if c is not None]
    return _LIBS


@contextlib.contextmanager
def single_blas_thread():
    """Run the block with one OpenBLAS thread, then restore the previous number."""
    saved = [(set_, get()) for get, set_ in _openblas_libs()]
    for set_, n in saved:
        if n != 1:
            set_(1)
    try:
        yield
    finally:
        for set_, n in saved:
            if n != 1:
                set_(n)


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
