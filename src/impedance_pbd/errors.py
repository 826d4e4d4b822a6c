"""The project's one exception type for bad input."""


class InputError(ValueError):
    """Bad input detected at a public boundary.

    The message is one line that names the file, field, row or option and says
    what was expected and what came.  The CLI turns it into exit status 2.
    """
