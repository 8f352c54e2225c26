"""cohfipy: continuum simulation of lightly-cohesive particles in gas-solid flows, on FiPy.

Declare a scene, run it, read the report::

    import cohfipy as cf
    scene = cf.Scene(cohesion=cf.Cohesion(v_a_crit=0.34e-2), solids_fraction=0.01)
    print(cf.run(scene).report["agglomerate_fraction"])

Homogeneous scenes never import FiPy.
"""
from . import closures
from .collision import Roughness
from .errors import InputError, RunError
from .model import Figure, Sweep, load_model
from .params import Box, Cohesion, Gas, Numerics, Options, Particles, Scene, apply_settings
from .scenes import run_scene as run

__version__ = "0.1.0"
__all__ = ["Box", "Cohesion", "Figure", "Gas", "InputError", "Numerics", "Options", "Particles",
           "Roughness", "RunError", "Scene", "Sweep", "apply_settings", "closures", "load_model", "run"]
