"""The folders of the model scripts being loaded, innermost last: the one home of that stack.

:func:`cohfipy.load_model` pushes a script's folder while the script runs, so that the relative
paths the script gives (another model script, a closure plugin ``"file.py:function"``) resolve
against its folder, not the current directory; :mod:`cohfipy.closures` reads it. A module of its
own so that neither of the two imports the other.
"""
from __future__ import annotations

import contextlib
import os

_folders: list[str] = []


@contextlib.contextmanager
def loading(path: str):
    """While the block runs, relative paths resolve against the folder of ``path`` first."""
    _folders.append(os.path.dirname(os.path.abspath(path)))
    try:
        yield
    finally:
        _folders.pop()


def beside_script(path: str):
    """``path`` joined to the folder of the script being loaded when a file is there; else None."""
    if not _folders or os.path.isabs(path):
        return None
    candidate = os.path.join(_folders[-1], path)
    return candidate if os.path.exists(candidate) else None


__all__ = ["loading", "beside_script"]
