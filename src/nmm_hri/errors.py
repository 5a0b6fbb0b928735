"""One root exception for the project; messages say what was expected and what was found."""


class NmmHriError(Exception):
    """Root of every error this package raises on purpose."""


class SessionFormatError(NmmHriError):
    """A session file is malformed; the message names the bad field."""


class ActionDefinitionError(NmmHriError):
    """The action definitions file is malformed."""


class MissingExtraError(NmmHriError):
    """An optional dependency is not installed; the message gives the pip command."""

    def __init__(self, module: str, extra: str) -> None:
        super().__init__(
            f"this needs the optional package {module!r}: pip install 'nmm-hri[{extra}]'"
        )
        self.module = module
        self.extra = extra


class RobotError(NmmHriError):
    """The robot refused or failed a motion (fault, protective stop, disconnect)."""
