"""Errors that cohfipy reports to its users."""


class InputError(ValueError):
    """Bad input: names the parameter, the value given and the allowed range.

    The CLI prints the message on one line and exits with status 2, before any work starts.
    """

    def __init__(self, parameter, value, allowed):
        self.parameter = parameter
        self.value = value
        self.allowed = allowed
        super().__init__(f"{parameter} = {value!r}: {allowed}")

    def __reduce__(self):   # rebuilt from its parts where it crosses to another process
        return type(self), (self.parameter, self.value, self.allowed)


class RunError(RuntimeError):
    """A run that could not finish (integrator failure, divergence); says where and when."""


class ClosureError(RunError):
    """A closure (usually a plugin) that raised, or returned something its kind does not allow."""

    def __init__(self, kind, label, problem):
        self.kind, self.label, self.problem = kind, label, problem
        super().__init__(f"closure {kind} '{label}' {problem}")

    def __reduce__(self):
        return type(self), (self.kind, self.label, self.problem)


#: exit statuses of the command line (documented in docs/usage.md)
EXIT_OK, EXIT_BAD_INPUT, EXIT_RUN_FAILED, EXIT_INTERRUPTED = 0, 2, 3, 130
EXIT_BROKEN_PIPE, EXIT_INTERNAL = 141, 1
EXIT_TERMINATED = 143   # 128 + SIGTERM, what a shell reports for a process SIGTERM ended


class Terminated(KeyboardInterrupt):
    """SIGTERM (a batch scheduler's time limit or pre-emption, ``kill``), raised in the main thread
    so that it ends a run the way Ctrl-C does: a field run keeps a checkpoint of its last good state,
    a sweep its finished points; the command line then exits with EXIT_TERMINATED."""
