"""cohfipy: continuum simulation of lightly-cohesive particles in gas-solid flows, on FiPy."""
__version__ = "0.1.0"
