"""The paper's riser (Case I, phi = 0.01, v_a,crit = 0.34 cm/s) with the Beetstra et al. (2007) drag law.

The drag law is the example plugin ``plugins/cohfipy_beetstra``, loaded by file path, so nothing
needs installing; after ``pip install examples/plugins/cohfipy_beetstra`` the same law is also
available by name, ``closures={"drag": "beetstra"}``. Every other closure is the built-in default.

Runs the homogeneous (uniform-state) scene with both drag laws and prints the results side by side:

    python examples/riser_beetstra.py
"""
import os

import cohfipy as cf
from cohfipy import homogeneous

PLUGIN = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                      "plugins", "cohfipy_beetstra", "cohfipy_beetstra", "__init__.py")

scene = cf.Scene(closures={"drag": PLUGIN + ":beetstra"}, name="riser_beetstra")
reference = cf.Scene(name="riser_koch_hill")   # same scene, built-in Koch-Hill-Benyahia drag

if __name__ == "__main__":
    rows = ("agglomerate_fraction", "entrainment_rate", "theta", "slip_singlet", "slip_doublet", "steady")
    results = {s.name: homogeneous.run(s).report for s in (scene, reference)}
    print(f"{'':22s}" + "".join(f"{name:>18s}" for name in results))
    for key in rows:
        cells = (str(r[key]) if isinstance(r[key], bool) else f"{r[key]:.6g}" for r in results.values())
        print(f"{key:22s}" + "".join(f"{c:>18s}" for c in cells))
