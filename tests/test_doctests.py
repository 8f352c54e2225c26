"""The Examples of the public API a user extends (the Scene, its settings, model scripts, a run,
the closure decorator and each kind's built-in default) run as doctests, in a process of their
own: the decorator's example registers a closure, which must not leak into the other tests."""
import subprocess
import sys

MODULES = ("cohfipy.params", "cohfipy.model", "cohfipy.scenes", "cohfipy.closures", "cohfipy.closures.drag",
           "cohfipy.closures.radial", "cohfipy.closures.kinetic", "cohfipy.closures.solids_drag",
           "cohfipy.closures.cohesion", "cohfipy.closures.exchange")

RUNNER = """
import doctest, importlib, sys
failed = attempted = 0
for name in sys.argv[1:]:
    r = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    failed += r.failed
    attempted += r.attempted
    print(name, r.attempted, r.failed)
sys.exit(1 if failed or not attempted else 0)
"""


def test_the_public_api_examples_run():
    proc = subprocess.run([sys.executable, "-c", RUNNER, *MODULES], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    counts = {line.split()[0]: int(line.split()[1]) for line in proc.stdout.splitlines() if line.startswith("cohfipy")}
    assert all(counts[m] > 0 for m in MODULES), counts   # every module has examples, and they ran
