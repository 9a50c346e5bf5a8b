"""One error hierarchy for everything a user can get wrong.

Every message is one sentence naming the offending input and what was allowed; the CLI
turns :class:`InputError` into that sentence and exit code 2.
"""


class AutosurgError(Exception):
    """Base of every error autosurg raises on purpose."""


class InputError(AutosurgError, ValueError):
    """Bad input from a user, a file or a sensor (CLI exit code 2)."""


class ScenarioError(InputError):
    """A scenario file that cannot be loaded or does not validate."""


class InconsistentFactsError(InputError):
    """Sensed facts that cannot all be true at once (refused before any solving)."""
