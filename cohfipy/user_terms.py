"""Terms a model script adds to a balance (``Scene.terms``), checked once and then evaluated.

A :class:`~cohfipy.params.Term` names a balance, a kind and a function of the local state
``f(phi_1, phi_2, theta)`` (solid fractions of singlets and doublets [-], granular temperature
[m^2 s^-2], numpy arrays or complex numbers, broadcast together) given as
``"package.module:function"`` or ``"path/to/file.py:function"`` (a relative path in a model script
resolves against the script's folder):

===================== ========== ===============================================================
balance               kind       the function returns, per unit volume
===================== ========== ===============================================================
``granular_energy``   ``source`` a gain of (3/2) rho_s phi theta [W m^-3], >= 0 (explicit)
``granular_energy``   ``sink``   a loss [W m^-3], >= 0 (made implicit as loss/theta x theta, any
                                 loss: it need not be proportional to theta; bounded at the theta
                                 floor like the collisional dissipation)
``momentum.singlets`` ``force``  a vertical body force on the phase [N m^-3], > 0 upwards (+y)
``momentum.doublets`` ``force``  the same on the doublets
``momentum.gas``      ``force``  the same on the gas
===================== ========== ===============================================================

The terms enter :meth:`cohfipy.physics.Physics.sources`, the one home of the local sources, so
they act in every scene that has the balance: the homogeneous scene, the field scenes on both
back ends (a field cell's sources are these), and the stability analysis, which differentiates
the sources by the complex step: a term's function must therefore accept complex input and give
the real answer as the real part.

Each term is checked when the scene is built, before any work, at a probe state (three cells,
dilute to dense, cool to hot): it must import, take the three arguments, return a real, finite
array of the cells' shape, with the sign its kind requires, and give its real result as the real
part of a complex call, its derivative the imaginary part. Every call during a run is checked for
shape, sign and finite values (a failure there stops the run, exit 3, naming the term). The
function sees the local state only: a scene constant it needs (the particle density, say) is the
plugin's own, and does not follow ``--set``. A plugin should not print: its output would mix
with ``--json -``.
"""
from __future__ import annotations

import inspect

import numpy as np

from .differentiable import COMPLEX_STEP
from .errors import ClosureError, InputError

#: balance -> the kinds of term it takes
BALANCES = {
    "granular_energy": ("source", "sink"),
    "momentum.singlets": ("force",),
    "momentum.doublets": ("force",),
    "momentum.gas": ("force",),
}
#: which phase a momentum term's force acts on
PHASE_OF = {"momentum.singlets": 0, "momentum.doublets": 1, "momentum.gas": 2}
#: the probe state a term is checked at: (phi_1, phi_2, theta), dilute to dense, cool to hot; not
#: round numbers, so that a law with a threshold at one (as drag at phi = 0.01) is not probed on it
PROBE = (np.array([1.07e-4, 1.13e-2, 0.317]), np.array([1.3e-6, 1.17e-3, 2.1e-2]),
         np.array([1.3e-8, 1.07e-4, 1.1e-2]))
NAMES = ("phi_1", "phi_2", "theta")
SIGNED = ("source", "sink")   # kinds whose value must be >= 0


class TermError(ClosureError):
    """A term's function that raised or returned what its kind does not allow (one line)."""

    def __init__(self, label, problem):
        super().__init__("term", label, problem)
        self.args = (f"{label} {problem}",)

    def __str__(self):
        return self.args[0]


class UserTerm:
    """A checked term: ``balance``, ``kind`` and the function, called as ``term(phi_1, phi_2,
    theta)`` with every result checked (ClosureError naming the term)."""

    def __init__(self, term, index: int, *, check: bool = True):
        """``check``: run the probe-state checks (the Scene does, when it is built; a Physics of
        that scene only loads the function again, from the import cache)."""
        from .closures import load_function, resolve_path

        self.balance, self.kind, self.spec = term.balance, term.kind, term.function
        self.label = f"terms[{index}] ({term.balance} {term.kind} {term.function})"
        parameter = f"terms[{index}].function"
        self.function = load_function(resolve_path(term.function), parameter)
        if check:
            self._check(term, parameter)

    def _check(self, term, parameter):
        if not callable(self.function):
            raise InputError(parameter, term.function, "is not a function")
        try:
            signature = inspect.signature(self.function)
            signature.bind(*PROBE)
        except TypeError as exc:
            raise InputError(parameter, term.function, f"must take (phi_1, phi_2, theta): {exc}") from None
        except ValueError:   # a builtin without a signature: the probe call decides
            signature = None
        if signature is not None:   # other names are fine; one of these in another place is a swap
            positional = [q.name for q in signature.parameters.values()
                          if q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)][:3]
            for i, name in enumerate(positional):
                if name in NAMES and NAMES.index(name) != i:
                    raise InputError(parameter, term.function, f"takes {name!r} as argument {i + 1}; the arguments "
                                                               "are (phi_1, phi_2, theta), in this order")
        try:
            real = self(*PROBE)
        except ClosureError as exc:
            raise InputError(parameter, term.function, exc.problem) from None
        self._check_complex_step(real, parameter, term.function)

    def _check_complex_step(self, real, parameter, spec):
        """The stability analysis differentiates the term by the complex step, Im f(x + ih)/h: on
        each argument at the probe state that must give the real result as the real part and the
        derivative that central differences give (a function that drops the imaginary part, say
        through math or float(), would silently linearise to zero)."""
        why = "must accept complex input, give its real result as the real part and its derivative as the " \
              "imaginary part (the stability analysis takes the complex step)"
        scale = float(np.max(np.abs(real))) + 1e-300
        for j in range(3):
            x = [p.astype(complex) for p in PROBE]
            h = COMPLEX_STEP * PROBE[j]
            x[j] = x[j] + 1j * h
            try:
                stepped = self._call(*x)
            except ClosureError as exc:
                raise InputError(parameter, spec, f"{why}: {exc.problem}") from None
            up, down = list(PROBE), list(PROBE)
            up[j], down[j] = PROBE[j] * (1 + 1e-6), PROBE[j] * (1 - 1e-6)
            try:
                central = (self._call(*up) - self._call(*down)) / (2e-6 * PROBE[j])
            except ClosureError as exc:
                raise InputError(parameter, spec, exc.problem) from None
            derivative = np.imag(stepped) / h
            same = np.shape(stepped) in (np.shape(real), ()) and np.allclose(np.real(stepped), real, rtol=1e-12, atol=0)
            if not same or not np.allclose(derivative * PROBE[j], central * PROBE[j], rtol=1e-4, atol=1e-6 * scale):
                raise InputError(parameter, spec, why)

    def _call(self, phi_1, phi_2, theta):
        try:   # copies: a plugin that writes into its arguments must not change the caller's state
            return np.asarray(self.function(np.array(phi_1), np.array(phi_2), np.array(theta)))
        except KeyboardInterrupt:
            raise
        except BaseException as exc:   # noqa: BLE001 - the plugin's own failure, reported as such
            raise TermError(self.label, f"raised {type(exc).__name__}: {exc}") from None

    def __call__(self, phi_1, phi_2, theta):
        value = self._call(phi_1, phi_2, theta)
        shape = np.broadcast(np.asarray(phi_1), np.asarray(phi_2), np.asarray(theta)).shape
        complex_in = any(np.iscomplexobj(x) for x in (phi_1, phi_2, theta))
        if value.dtype.kind not in "fiu" + ("c" if complex_in else ""):
            why = "returned complex values for real input" if value.dtype.kind == "c" else \
                f"returned {value.dtype} values, not numbers"
            raise TermError(self.label, why)
        if value.shape not in (shape, ()):
            raise TermError(self.label, f"returned shape {value.shape}, not the cells' {shape}")
        if not np.all(np.isfinite(value)):
            raise TermError(self.label, "returned a value that is not finite")
        if self.kind in SIGNED and np.any(np.real(value) < 0.0):
            raise TermError(self.label, f"a {self.kind} must be >= 0 (it returned "
                                                   f"{float(np.min(np.real(value))):.3g})")
        return value + 0.0 * (phi_1 + phi_2 + theta)


def check_term(term, index: int) -> None:
    """InputError naming ``terms[index]`` unless the :class:`cohfipy.Term` ``term`` is well
    formed (its function checked at the probe state, see the module doc)."""
    if not isinstance(term.balance, str) or term.balance not in BALANCES:
        raise InputError(f"terms[{index}].balance", term.balance, f"must be one of {', '.join(BALANCES)}")
    if not isinstance(term.kind, str) or term.kind not in BALANCES[term.balance]:
        raise InputError(f"terms[{index}].kind", term.kind,
                         f"must be one of {', '.join(BALANCES[term.balance])} for {term.balance}")
    if not isinstance(term.function, str) or ":" not in term.function:
        raise InputError(f"terms[{index}].function", term.function,
                         "must be 'package.module:function' or 'path/to/file.py:function'")
    UserTerm(term, index)


__all__ = ["BALANCES", "PHASE_OF", "UserTerm", "TermError", "check_term"]
