import dataclasses
import importlib.util
import os
import pathlib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")
BEETSTRA_FILE = pathlib.Path(ROOT) / "examples" / "plugins" / "cohfipy_beetstra" / "cohfipy_beetstra" / "__init__.py"


def example_beetstra():
    """The example plugin's drag law, imported from its file without touching the registry."""
    spec = importlib.util.spec_from_file_location("_tests_example_beetstra", BEETSTRA_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.beetstra


@pytest.fixture(scope="session")
def models_dir():
    return MODELS


def closure_outputs(result):
    """The outputs of a closure result as a list of arrays: dataclass fields, tuple members or itself."""
    if dataclasses.is_dataclass(result):
        return [getattr(result, f.name) for f in dataclasses.fields(result)]
    if isinstance(result, tuple):
        return list(result)
    return [result]
