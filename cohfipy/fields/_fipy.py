"""Importing FiPy the way cohfipy needs it: scipy solvers, FiPy's argv parsing and its numpy-2
DeprecationWarning kept away from the user (docs/fields.md: FiPy reads --petsc/--trilinos/... from
sys.argv, and a user with petsc4py would silently get FiPy's PETSc suite without FIPY_SOLVERS)."""
from __future__ import annotations

import os
import sys
import warnings

_fp = None


def fipy():
    """The fipy module, imported once with FIPY_SOLVERS=scipy and an empty argv."""
    global _fp
    if _fp is None:
        os.environ.setdefault("FIPY_SOLVERS", "scipy")
        argv, sys.argv = sys.argv, sys.argv[:1]
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                import fipy as module
        finally:
            sys.argv = argv
        _fp = module
    return _fp
