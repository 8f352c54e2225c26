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
  ``"path/to/file.py:function"``), with the same required parameters as the built-in default of
  its kind;
* any name registered by an installed package through the entry-point group
  ``cohfipy.closures``; the entry-point name is ``"kind.name"``, e.g. ``drag.beetstra = mypkg:beetstra``.

A plugin module may also use the :func:`closure` decorator to register its functions when imported.
"""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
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
_loaded = False
_in_progress = False


def _first_line(func) -> str:
    doc = inspect.getdoc(func) or ""
    return doc.strip().splitlines()[0] if doc.strip() else ""


def closure(kind: str, name: str | None = None, *, description: str | None = None):
    """Decorator: register ``func`` as closure ``name`` (default: its ``__name__``) of ``kind``."""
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
        kind, _, name = ep.name.partition(".")
        if kind not in KINDS or not name:
            raise InputError(f"entry point {ENTRY_POINT_GROUP}:{ep.name}", ep.value,
                             f"name must be 'kind.name' with kind one of {sorted(KINDS)}")
        if (kind, name) in _registry and _registry[(kind, name)].origin == "built-in":
            raise InputError(f"entry point {ENTRY_POINT_GROUP}:{ep.name}", ep.value,
                             "would replace a built-in closure; choose another name")
        func = ep.load()
        dist = getattr(ep, "dist", None)
        _check_signature(kind, func, f"entry point {ep.name}")
        _registry[(kind, name)] = Closure(kind, name, func, _first_line(func),
                                          f"entry point {dist.name if dist else ep.value}")
    _loaded = True   # only once everything loaded: a bad entry point fails every time, not once


def _required_parameters(func) -> list[str]:
    return [p.name for p in inspect.signature(func).parameters.values()
            if p.default is inspect.Parameter.empty
            and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]


def _check_signature(kind: str, func, label: str):
    """A plugin must take the built-in default's required parameters, by name and in order."""
    reference = _registry[(kind, KINDS[kind])].function
    want = _required_parameters(reference)
    try:
        have = list(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        raise InputError(f"closures.{kind}", label, "is not a Python function") from None
    if not callable(func) or have[: len(want)] != want or _required_parameters(func) != want:
        raise InputError(f"closures.{kind}", label,
                         f"must take the parameters ({', '.join(want)}) like the built-in "
                         f"'{KINDS[kind]}'; it takes ({', '.join(have)})")


def _load_path(kind: str, spec: str):
    module_name, _, func_name = spec.rpartition(":")
    try:
        if module_name.endswith(".py") or os.sep in module_name:
            if not os.path.isfile(module_name):
                raise InputError(f"closures.{kind}", spec, f"file {module_name!r} does not exist")
            mspec = importlib.util.spec_from_file_location(
                f"cohfipy_plugin_{abs(hash(os.path.abspath(module_name)))}", module_name)
            module = importlib.util.module_from_spec(mspec)
            mspec.loader.exec_module(module)
        else:
            module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(f"closures.{kind}", spec, f"cannot import module {module_name!r} ({exc})") from None
    func = getattr(module, func_name, None)
    if func is None:
        raise InputError(f"closures.{kind}", spec, f"module {module_name!r} has no attribute {func_name!r}")
    _check_signature(kind, func, spec)
    return Closure(kind, spec, func, _first_line(func), f"plugin {module_name}")


def lookup(kind: str, name: str | None = None) -> Closure:
    """The :class:`Closure` record of ``kind`` called ``name`` (default: the kind's built-in)."""
    _load_builtins_and_entry_points()
    if kind not in KINDS:
        raise InputError("closure kind", kind, f"must be one of {sorted(KINDS)}")
    name = KINDS[kind] if name is None else name
    if callable(name):
        _check_signature(kind, name, getattr(name, "__name__", repr(name)))
        return Closure(kind, getattr(name, "__name__", "custom"), name, _first_line(name), "object")
    if (kind, name) in _registry:
        return _registry[(kind, name)]
    if ":" in name:
        record = _load_path(kind, name)
        _registry[(kind, name)] = record
        return record
    raise InputError(f"closures.{kind}", name,
                     f"unknown; known: {', '.join(available(kind))} (or 'module:function')")


def get(kind: str, name: str | None = None) -> Callable:
    """The callable closure of ``kind`` called ``name``; e.g. ``get("drag", "koch_hill_benyahia")``."""
    return lookup(kind, name).function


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
