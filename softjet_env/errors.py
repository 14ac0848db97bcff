"""The one exception type for bad input, so callers can catch parameter mistakes in one place."""


class ParameterError(ValueError):
    """A parameter is missing, malformed or outside its allowed range.

    ``key`` names the offending parameter (a dotted path into a prototype file where there is
    one); the message says what is allowed.
    """

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}")
