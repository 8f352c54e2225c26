"""What every cohfipy command shares: the argument parser with one-line errors, loading a model
script with its --set settings, negative numbers as option values, and the handler that turns
whatever ends a command into one line and an exit status (docs/usage.md: exit statuses)."""
from __future__ import annotations

import argparse
import os
import re
import sys
import warnings

from .errors import (EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_RUN_FAILED,
                     EXIT_TERMINATED, InputError, RunError, Terminated)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit status 2."""

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def load(args):
    """(model, scene) from ``args.model`` and its ``--set`` settings."""
    from .model import load_model
    from .params import apply_settings

    model = load_model(args.model)
    scene = apply_settings(model.scene, args.set or [])
    return model, scene


_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


def attach_negative_numbers(argv: list) -> list:
    """``--hamaker -1e-19`` -> ``--hamaker=-1e-19``: argparse would read -1e-19 as an option, so
    the bad value would never reach the check that names it and its allowed range."""
    out = []
    for token in argv:
        if out and _NEGATIVE_NUMBER.match(token) and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def guarded(work, prog: str, *, console: bool = False) -> int:
    """Run ``work()`` and turn whatever ends it into one line on stderr and an exit status.
    NumPy's floating-point RuntimeWarnings are silenced (they would be extra lines; the runs check
    their values themselves)."""
    shown = set()

    def one_line(message, category, *args, **kwargs):   # a user's warning: one line, once
        text = str(message)
        if text not in shown:
            shown.add(text)
            print(f"{prog}: warning: {text}", file=sys.stderr)

    previous = _raise_on_sigterm()
    try:
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", category=RuntimeWarning)
                warnings.showwarning = one_line
                return work()
        except InputError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except RunError as exc:
            print(f"{prog}: run failed: {exc}; {_kept()}", file=sys.stderr)
            return EXIT_RUN_FAILED
        except Terminated:
            print(f"{prog}: terminated by SIGTERM; {_kept()}", file=sys.stderr)
            if console:
                _last_line()
            return EXIT_TERMINATED
        except KeyboardInterrupt:
            print(f"{prog}: interrupted; {_kept()}", file=sys.stderr)
            if console:
                _last_line()
            return EXIT_INTERRUPTED
        except BrokenPipeError:
            raise
        except Exception as exc:   # noqa: BLE001 - a bug of ours: one line, the traceback on request
            if os.environ.get("COHFIPY_DEBUG"):
                raise
            print(f"{prog}: internal error: {type(exc).__name__}: {exc} (a bug; please report it, "
                  "with COHFIPY_DEBUG=1 for the traceback)", file=sys.stderr)
            return EXIT_INTERNAL
        finally:
            if console:
                _quiet_exit()
            _restore_sigterm(previous)
    except BrokenPipeError:
        # the reader went away: stop writing, quietly (Python would complain when flushing at exit)
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE
    except Terminated:          # a second signal while reporting the first
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


def _raise_on_sigterm():
    """SIGTERM raises Terminated in the main thread (the previous handler is returned; None where
    signals cannot be set, e.g. main() called from a thread)."""
    import signal

    def handler(signum, frame):
        raise Terminated()

    try:
        return signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):
        return None


def _restore_sigterm(previous):
    import signal

    if previous is not None:
        try:
            signal.signal(signal.SIGTERM, previous)
        except (ValueError, OSError):
            pass


def _kept() -> str:
    from . import io

    return io.kept_summary()


def _last_line():
    """After the one line an interrupted run prints, nothing more reaches the user: standard error
    goes to /dev/null for the rest of the exit. The exit's hooks are libraries' (dask closes a
    LocalCluster that a Ctrl-C caught half-started, and that close printed a traceback)."""
    try:
        sys.stderr.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
    except (OSError, ValueError):
        pass


def _quiet_exit():
    """Once the work is over, a late Ctrl-C must not turn a finished run into a killed one."""
    import signal

    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except (ValueError, OSError):   # not the main thread (main() called from a thread)
        pass


__all__ = ["Parser", "attach_negative_numbers", "guarded", "load"]
