"""cohfipy: continuum simulation of lightly-cohesive particles in gas-solid flows, on FiPy.

Declare a scene, run it, read the report::

    import cohfipy as cf
    scene = cf.Scene(cohesion=cf.Cohesion(v_a_crit=0.34e-2), solids_fraction=0.01)
    print(cf.run(scene).report["agglomerate_fraction"])

The names below are imported on first use, so that ``import cohfipy`` (and the command line's
start, and its refusal of bad input) costs only what is used. Homogeneous scenes never import FiPy.
"""
from importlib import import_module

__version__ = "0.2.0"

_EXPORTS = {
    "Box": "params", "Cohesion": "params", "Gas": "params", "Numerics": "params", "Options": "params",
    "Particles": "params", "Roughness": "params", "Scene": "params", "Term": "params", "apply_settings": "params",
    "Figure": "model", "Sweep": "model", "load_model": "model",
    "InputError": "errors", "RunError": "errors", "ClosureError": "errors",
    "Physics": "physics",
}
__all__ = sorted([*_EXPORTS, "closures", "run"])


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    elif name == "run":
        value = import_module(".scenes", __name__).run_scene
    elif name == "closures":
        value = import_module(".closures", __name__)
    else:
        raise AttributeError(f"module 'cohfipy' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return __all__
