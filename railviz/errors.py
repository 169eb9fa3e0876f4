"""Errors a user can cause. The CLI turns them into a one-line message and exit code 2."""


class UserError(ValueError):
    """Base class: a bad input the user can fix; the message says what and how."""


class ScenarioError(UserError):
    """A scenario file or override is invalid (names the file, key, value and what is allowed)."""


class SimulationError(UserError):
    """A run diverged or cannot be set up with these values."""
