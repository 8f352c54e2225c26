"""The closure library and its plugin registry.

Closures are pure, vectorised functions of numpy arrays in SI units (no FiPy types), so the
homogeneous ODEs, the FiPy coefficient fields and the stability Jacobian all call the same code.
They are registered by *kind* and *name*:

==============  ===========================================================  =====================
kind            what it returns                                              built-in default
==============  ===========================================================  =====================
``drag``        gas-solid drag coefficient beta_i [kg m^-3 s^-1]             ``koch_hill_benyahia``
``radial``      pair radial distribution function at contact g0_ij [-]       ``carnahan_starling``
``kinetic``     Garzo-Dufty transport coefficients (``KineticCoefficients``) ``garzo_dufty_1999``
``solids_drag`` singlet-doublet drag coefficient K21 [kg m^-3 s^-1]          ``iddir_arastoopour``
``cohesion``    success factors and <e_eff> (``CohesionFactors``)            ``kellogg_2017``
``exchange``    gas-solid fluctuation-energy exchange J_gas [W m^-3]         ``gidaspow``
==============  ===========================================================  =====================

Where a name is accepted, so is

* ``"package.module:function"``: a function importable from Python's path (or a file path
  ``"path/to/file.py:function"``; a relative path in a model script resolves against the script's
  folder, as :func:`cohfipy.load_model` does) that accepts the positional parameters of its kind's
  built-in default, in that order (``*args, **kwargs`` wrappers are fine). Every result it returns
  is checked (numbers, real for real inputs, shape, finite, sign: e.g. a drag coefficient > 0
  where its species is present; vectorised, a few microseconds a call) and an exception it raises
  (``sys.exit()`` included) is reported as one line naming it;
* any name registered by an installed package through the entry-point group
  ``cohfipy.closures``; the entry-point name is ``"kind.name"``, e.g. ``drag.beetstra = mypkg:beetstra``.
  An entry point that cannot be loaded is reported once, as a warning line, and only a run that
  names it fails.

A plugin module may also use the :func:`closure` decorator to register its functions when imported.
"""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from dataclasses import dataclass
from typing import Callable

from ..errors import InputError

KINDS = {
    "drag": "koch_hill_benyahia",
    "radial": "carnahan_starling",
    "kinetic": "garzo_dufty_1999",
    "solids_drag": "iddir_arastoopour",
    "cohesion": "kellogg_2017",
    "exchange": "gidaspow",
}
_BUILTIN_MODULES = ("drag", "radial", "kinetic", "solids_drag", "cohesion", "exchange")
ENTRY_POINT_GROUP = "cohfipy.closures"


@dataclass(frozen=True)
class Closure:
    kind: str
    name: str
    function: Callable
    description: str
    origin: str  # "built-in", "entry point <dist>", "plugin <path>"


_registry: dict[tuple[str, str], Closure] = {}
_broken: dict[tuple[str, str], str] = {}   # (kind, name) -> why its entry point is not usable
_loaded = False
_in_progress = False


def _first_line(func) -> str:
    doc = inspect.getdoc(func) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def closure(kind: str, name: str | None = None, *, description: str | None = None):
    """Decorator: register ``func`` as closure ``name`` (default: its ``__name__``) of ``kind``.

    Parameters
    ----------
    kind : str
        One of KINDS (``drag``, ``radial``, ``kinetic``, ``solids_drag``, ``cohesion``,
        ``exchange``); the function must take the positional parameters of that kind's built-in
        default, in its order (``*args, **kwargs`` wrappers are fine).
    name : str, optional
        The name a Scene's ``closures`` gives; default: the function's ``__name__``. A built-in
        name cannot be taken.
    description : str, optional
        One line for ``cohfipy closures``; default: the docstring's first line.

    Raises
    ------
    cohfipy.InputError
        An unknown kind, a built-in name, or a signature that does not fit the kind.

    Examples
    --------
    Stokes drag on every size, registered from a plugin module and chosen by name:

    >>> import cohfipy as cf
    >>> from cohfipy.closures import closure
    >>> @closure("drag", "stokes_example")
    ... def stokes(phi, phi_i, slip, d_i, rho_g, mu_g):
    ...     \"\"\"Stokes drag 18 mu_g phi_i / d_i^2 [kg m^-3 s^-1].\"\"\"
    ...     return 18.0 * mu_g * phi_i / d_i**2 + 0.0 * slip
    >>> cf.Scene(closures={"drag": "stokes_example"}).closures["drag"]
    'stokes_example'

    A function whose parameters do not fit its kind is refused at once:

    >>> @closure("radial", "two_few_example")
    ... def g0(phi):
    ...     return 1.0 / (1.0 - phi)
    Traceback (most recent call last):
    ...
    cohfipy.errors.InputError: ...
    """
    if kind not in KINDS:
        raise InputError("closure kind", kind, f"must be one of {sorted(KINDS)}")

    def register(func):
        key = (kind, name or func.__name__)
        builtin = func.__module__.startswith("cohfipy.closures.")
        if not builtin:   # a plugin module's decorated function: same checks as any plugin
            _load_builtins_and_entry_points()
            if key in _registry and _registry[key].origin == "built-in":
                raise InputError(f"closures.{kind}", key[1], "is a built-in name; choose another")
            _check_signature(kind, func, f"{func.__module__}:{func.__name__}")
        origin = "built-in" if builtin else f"plugin {func.__module__}"
        _registry[key] = Closure(kind, key[1], func, description or _first_line(func), origin)
        func.cohfipy_kind = kind
        return func

    return register


def _load_builtins_and_entry_points():
    global _loaded, _in_progress
    if _loaded or _in_progress:   # a plugin imported by an entry point may register meanwhile
        return
    _in_progress = True
    try:
        _load_all()
    finally:
        _in_progress = False


def _load_all():
    global _loaded
    for mod in _BUILTIN_MODULES:
        module = importlib.import_module(f"{__name__}.{mod}")
        for func in vars(module).values():   # re-register if the registry was cleared
            kind = getattr(func, "cohfipy_kind", None)
            if kind and getattr(func, "__module__", "") == module.__name__ and (kind, func.__name__) not in _registry:
                _registry[(kind, func.__name__)] = Closure(kind, func.__name__, func, _first_line(func), "built-in")
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            _load_entry_point(ep)
        except InputError as exc:   # one broken plugin package must not stop every command
            kind, _, name = ep.name.partition(".")
            _broken[(kind, name)] = str(exc)
            import multiprocessing

            if multiprocessing.parent_process() is None:   # once, not again in each sweep worker
                print(f"cohfipy: warning: {exc}; ignored (only a run that names it fails)", file=sys.stderr)
    _loaded = True


def _load_entry_point(ep):
    kind, _, name = ep.name.partition(".")
    if kind not in KINDS or not name:
        raise InputError(f"entry point {ENTRY_POINT_GROUP}:{ep.name}", ep.value,
                         f"name must be 'kind.name' with kind one of {sorted(KINDS)}")
    if (kind, name) in _registry and _registry[(kind, name)].origin == "built-in":
        raise InputError(f"entry point {ENTRY_POINT_GROUP}:{ep.name}", ep.value,
                         "would replace a built-in closure; choose another name")
    try:
        func = ep.load()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:   # noqa: BLE001 - an installed plugin that does not import (or exits)
        raise InputError(f"entry point {ENTRY_POINT_GROUP}:{ep.name}", ep.value,
                         f"cannot be loaded: {_where(exc)}") from None
    dist = getattr(ep, "dist", None)
    _check_signature(kind, func, f"entry point {ep.name}")
    _registry[(kind, name)] = Closure(kind, name, func, _first_line(func),
                                      f"entry point {dist.name if dist else ep.value}")


def _where(exc: BaseException) -> str:
    """'SyntaxError at file.py:3: invalid syntax' - an exception and where it was raised, one line."""
    if isinstance(exc, SyntaxError):
        return f"SyntaxError at {exc.filename}:{exc.lineno}: {exc.msg}"
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    at = f" at {frames[-1].filename}:{frames[-1].lineno}" if frames else ""
    return f"{type(exc).__name__}{at}: {exc}"


def _positional_names(func) -> list[str]:
    return [p.name for p in inspect.signature(func).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]


def parameters(kind: str) -> list[str]:
    """The positional parameters every closure of ``kind`` is called with (its default's)."""
    return _positional_names(_registry[(kind, KINDS[kind])].function)


def _check_signature(kind: str, func, label: str):
    """A plugin must accept the kind's positional parameters in the kind's order.

    Whatever binds is accepted (``*args, **kwargs`` wrappers, other parameter names, extra
    optional parameters); a call that cannot bind (too few or too many required parameters) or a
    parameter of the kind's in another position is refused before any work.
    """
    want = parameters(kind)
    signature_text = f"({', '.join(want)})"
    if not callable(func):
        raise InputError(f"closures.{kind}", label, f"is not callable; it must be a function {signature_text}")
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return   # no introspectable signature (a C function): its first call is checked instead
    try:
        sig.bind(*want)
    except TypeError as exc:
        have = ", ".join(str(p) for p in sig.parameters.values())
        raise InputError(f"closures.{kind}", label,
                         f"must accept the parameters {signature_text} like the built-in '{KINDS[kind]}'; "
                         f"it takes ({have}): {exc}") from None
    named = _positional_names(func)
    for position, name in enumerate(named[:len(want)]):
        if name in want and want.index(name) != position:
            raise InputError(f"closures.{kind}", label,
                             f"takes '{name}' as parameter {position + 1}, but closures of kind '{kind}' are "
                             f"called with {signature_text} in this order")


def accepts_keyword(func, name: str) -> bool:
    """Whether ``func`` can be called with the keyword ``name`` (options such as chi_derivative)."""
    target = getattr(func, "__wrapped_closure__", func)
    try:
        params = inspect.signature(target).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) or p.kind == p.VAR_KEYWORD
               for p in params)


# --------------------------------------------------------------------------------------------
# What each kind must return (checked on every call of a plugin, and by Physics.diagnose when a
# run produces a non-finite value): (fields to check, sign rule, upper bound or None)
_RESULT_RULES = {
    "drag": ((None,), "positive_where_present", None),
    "radial": ((0, 1), "positive", None),
    "kinetic": (("pressure", "mu_s", "mu_b", "kappa_theta", "mu_n", "zeta0", "zeta_U"), "nonnegative_first_5", None),
    "kinetic.cooling_rate": ((None,), "nonnegative", None),   # the homogeneous fast path: zeta0 [s^-1]
    "solids_drag": ((None,), "nonnegative", None),
    "cohesion": (("s_agg", "s_brk", "e_eff"), "unit_interval", 1.0),
    "exchange": ((None,), "nonnegative", None),
}


def _fields(kind, result):
    names, _, _ = _RESULT_RULES[kind]
    out = []
    for name in names:
        if name is None:
            out.append(("value", result))
        elif isinstance(name, int):
            if not isinstance(result, (tuple, list)) or len(result) != 2:
                raise TypeError("must return a pair (g0_11, g0_12)")
            out.append((("g0_11", "g0_12")[name], result[name]))
        else:
            if not hasattr(result, name):
                raise TypeError(f"must return an object with a field '{name}'")
            out.append((name, getattr(result, name)))
    return out


def check_result(kind: str, label: str, result, args) -> None:
    """Refuse a closure result that is not numeric, complex for real inputs, of the wrong shape,
    not finite or of the wrong sign for its kind: raises :class:`cohfipy.errors.ClosureError`
    naming the closure. ``args``: the positional arguments it was called with. A good result costs
    a few vectorised reductions (~10 us on the homogeneous scene's scalar states)."""
    from ..errors import ClosureError
    import numpy as np

    shape = np.broadcast(*args).shape
    complex_in = np.result_type(*args).kind == "c"
    try:
        fields = _fields(kind, result)
    except TypeError as exc:
        raise ClosureError(kind, label, f"{exc}; it returned {type(result).__name__}") from None
    rule = _RESULT_RULES[kind][1]
    for i, (name, value) in enumerate(fields):
        what = "" if name == "value" else f" {name}"
        try:
            array = np.asarray(value)
            numeric = array.dtype.kind in "biufc"
        except Exception:   # noqa: BLE001 - anything that is not an array of numbers
            numeric = False
        if not numeric:
            raise ClosureError(kind, label, f"returned{what or ' a'} {type(value).__name__}, not numbers")
        if array.dtype.kind == "c" and not complex_in:
            raise ClosureError(kind, label, f"returned complex{what or ' values'} for real inputs")
        if array.shape != shape:
            try:
                if np.broadcast_shapes(array.shape, shape) != shape:
                    raise ValueError
            except ValueError:
                raise ClosureError(kind, label, f"returned{what} of shape {array.shape} for inputs of shape "
                                                f"{shape}") from None
            if kind == "drag" and shape and (array.ndim != len(shape) or array.shape[0] != shape[0]):
                raise ClosureError(kind, label, f"returned shape {array.shape} for inputs of shape {shape}: it must "
                                                "return one coefficient per species, along the first axis of phi_i")
        real = array.real if complex_in else array
        if not np.isfinite(array).all():
            raise ClosureError(kind, label, f"returned a non-finite{what or ' value'} "
                                            f"({_first_bad(real, ~np.isfinite(array))})")
        if rule in ("positive", "positive_where_present"):
            bad = real <= 0
            if rule == "positive_where_present":   # drag: phi_i is the second argument
                bad = bad & (np.real(args[1]) > 0)
            if bad.any():
                raise ClosureError(kind, label, f"returned{what} <= 0 ({_first_bad(real, bad)}); it must be > 0"
                                   + (" where the species is present" if rule == "positive_where_present" else ""))
        elif rule == "nonnegative" or (rule == "nonnegative_first_5" and i < 5):
            if not (real >= 0).all():
                raise ClosureError(kind, label, f"returned a negative{what or ' value'} "
                                                f"({_first_bad(real, real < 0)}); it must be >= 0")
        elif rule == "unit_interval":
            if not ((real >= 0) & (real <= 1.0)).all():
                raise ClosureError(kind, label, f"returned{what} outside [0, 1] "
                                                f"({_first_bad(real, (real < 0) | (real > 1.0))})")


def _first_bad(values, mask):
    import numpy as np

    values = np.broadcast_to(values, np.broadcast_shapes(np.shape(values), np.shape(mask)))
    return f"{float(values[np.broadcast_to(mask, values.shape)].flat[0]):.6g}"


class GuardedClosure:
    """A plugin closure as Physics calls it: every result is checked (:func:`check_result`, ~6 us
    a call: measured with a wrapper of the built-in drag on models/riser.py, 369 calls, +3 ms or
    +20 % of the integration, +1 % of the command's 0.4 s) and
    anything it raises, ``SystemExit`` and other ``BaseException`` s included (not Ctrl-C),
    becomes a one-line :class:`cohfipy.errors.ClosureError` naming it."""

    def __init__(self, kind: str, label: str, function):
        self.kind, self.label, self.__wrapped_closure__ = kind, label, function
        fast = getattr(function, "cooling_rate", None)
        if kind == "kinetic" and fast is not None:   # the homogeneous fast path, guarded alike
            self.cooling_rate = GuardedClosure("kinetic.cooling_rate", label, fast)

    def __call__(self, *args, **kwargs):
        from ..errors import ClosureError

        try:
            result = self.__wrapped_closure__(*args, **kwargs)
        except (ClosureError, KeyboardInterrupt):
            raise
        except BaseException as exc:   # noqa: BLE001 - a plugin's own failure (or exit), reported as such
            raise ClosureError(self.kind, self.label, f"raised {type(exc).__name__}: {exc}") from None
        check_result(self.kind, self.label, result, args)
        return result


def _is_file_spec(module_name: str) -> bool:
    return module_name.endswith(".py") or os.sep in module_name or (os.altsep or os.sep) in module_name


def resolve_path(name):
    """A relative ``"path/to/file.py:function"`` given in a model script, resolved against the
    script's folder when the file is there (as :func:`cohfipy.load_model` resolves model paths);
    every other name as it is."""
    if not isinstance(name, str) or ":" not in name:
        return name
    module_name, _, func_name = name.rpartition(":")
    if not module_name or not _is_file_spec(module_name) or os.path.isabs(module_name):
        return name
    from ..scripts import beside_script

    candidate = beside_script(module_name)
    return f"{candidate}:{func_name}" if candidate and os.path.isfile(candidate) else name


def load_function(spec: str, parameter: str):
    """The function a ``"package.module:function"`` or ``"path/to/file.py:function"`` names,
    imported (a file by its path, once per process: later calls reuse it); any failure is an
    InputError naming ``parameter``."""
    key = (spec, os.path.abspath(spec.rpartition(":")[0]) if _is_file_spec(spec.rpartition(":")[0]) else "")
    if key not in _FUNCTIONS:
        _FUNCTIONS[key] = _load_function(spec, parameter)
    return _FUNCTIONS[key]


_FUNCTIONS: dict = {}   # (spec, absolute file) -> the function load_function imported


def _load_function(spec: str, parameter: str):
    module_name, _, func_name = spec.rpartition(":")
    if not module_name.strip() or not func_name.strip():
        raise InputError(parameter, spec, "must be 'package.module:function' or 'path/to/file.py:function'")
    try:
        if _is_file_spec(module_name):
            if os.path.isdir(module_name):
                raise InputError(parameter, spec, f"{module_name!r} is a folder, not a Python file (.py)")
            if not os.path.isfile(module_name):
                raise InputError(parameter, spec, f"file {module_name!r} does not exist")
            if not module_name.endswith(".py"):
                raise InputError(parameter, spec, f"{module_name!r} is not a Python file (.py)")
            mspec = importlib.util.spec_from_file_location(
                f"cohfipy_plugin_{abs(hash(os.path.abspath(module_name)))}", module_name)
            module = importlib.util.module_from_spec(mspec)
            mspec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except (InputError, KeyboardInterrupt):
        raise
    except ImportError as exc:
        raise InputError(parameter, spec, f"cannot import module {module_name!r} ({exc})") from None
    except BaseException as exc:   # noqa: BLE001 - the plugin module's own error (syntax, raising or exiting at import)
        raise InputError(parameter, spec, f"importing {module_name!r} failed: {_where(exc)}") from None
    func = getattr(module, func_name, None)
    if func is None:
        raise InputError(parameter, spec, f"module {module_name!r} has no attribute {func_name!r}")
    return func


def _load_path(kind: str, spec: str):
    func = load_function(spec, f"closures.{kind}")
    _check_signature(kind, func, spec)
    return Closure(kind, spec, func, _first_line(func), f"plugin {spec.rpartition(':')[0]}")


def lookup(kind: str, name: str | None = None, *, parameter: str | None = None) -> Closure:
    """The :class:`Closure` record of ``kind`` called ``name`` (default: the kind's built-in).

    ``parameter``: the setting the name came from, for the error message (default closures.<kind>).
    """
    _load_builtins_and_entry_points()
    if kind not in KINDS:
        raise InputError("closure kind", kind, f"must be one of {sorted(KINDS)}")
    name = KINDS[kind] if name is None else name
    if not callable(name) and not isinstance(name, str):
        raise InputError(parameter or f"closures.{kind}", name, "must be a closure name or 'module:function'")
    if callable(name):
        _check_signature(kind, name, getattr(name, "__name__", repr(name)))
        return Closure(kind, getattr(name, "__name__", "custom"), name, _first_line(name), "object")
    if (kind, name) in _registry:
        return _registry[(kind, name)]
    if (kind, name) in _broken:
        raise InputError(parameter or f"closures.{kind}", name, f"cannot be used: {_broken[(kind, name)]}")
    if ":" in name:
        record = _load_path(kind, name)
        _registry[(kind, name)] = record
        return record
    raise InputError(parameter or f"closures.{kind}", name,
                     f"unknown; known: {', '.join(available(kind))} (or 'module:function')")


def get(kind: str, name: str | None = None) -> Callable:
    """The callable closure of ``kind`` called ``name``; e.g. ``get("drag", "koch_hill_benyahia")``."""
    return lookup(kind, name).function


def guarded(kind: str, name: str | None = None) -> Callable:
    """The closure as the physics calls it: built-ins as they are, plugins wrapped in
    :class:`GuardedClosure` (every result checked, exceptions named)."""
    record = lookup(kind, name)
    if record.origin == "built-in":
        return record.function
    return GuardedClosure(kind, record.name, record.function)


def available(kind: str | None = None) -> list[str]:
    """Registered names of one kind (sorted), or ``"kind.name"`` of every closure."""
    _load_builtins_and_entry_points()
    if kind is None:
        return sorted(f"{k}.{n}" for k, n in _registry)
    return sorted(n for k, n in _registry if k == kind)


def records() -> list[Closure]:
    """Every registered closure, sorted by kind and name."""
    _load_builtins_and_entry_points()
    return [_registry[key] for key in sorted(_registry)]
