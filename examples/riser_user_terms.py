"""The paper's riser with terms added by this script (cohfipy.Term): an extra damping of the
granular energy, and a downward pull on the singlets that the gas takes up, from
examples/user_terms.py. They act in every
scene: ``cohfipy run examples/riser_user_terms.py --scene homogeneous`` (or 1d, 2d, 3d) and
``cohfipy stability examples/riser_user_terms.py``.
"""
import dataclasses

import cohfipy as cf

riser = cf.load_model("../models/riser.py").scene

scene = dataclasses.replace(riser, name="riser_user_terms", terms=(
    cf.Term("granular_energy", "sink", "user_terms.py:damping"),
    cf.Term("momentum.singlets", "force", "user_terms.py:pull_down_singlets"),
    cf.Term("momentum.gas", "force", "user_terms.py:push_up_gas"),
))
