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


class RunError(RuntimeError):
    """A run that could not finish (integrator failure, divergence); says where and when."""
