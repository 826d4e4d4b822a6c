"""The project's exception type for bad input and warning type for doubtful input."""

import warnings

__all__ = ["InputError", "InputWarning", "warn_input"]


class InputError(ValueError):
    """Bad input detected at a public boundary.

    The message is one line that names the file, field, row or option and says
    what was expected and what came.  The CLI turns it into exit status 2.
    """


class InputWarning(UserWarning):
    """Input that is probably a mistake, or that was adjusted (e.g. resampled).

    Issued with :func:`warnings.warn`, so a library user can catch it
    (``warnings.catch_warnings(record=True)``), turn it into an error
    (``warnings.simplefilter("error", InputWarning)``) or silence it
    (``warnings.simplefilter("ignore", InputWarning)``).  The CLI prints each
    one as one line ``impedance-pbd: warning: ...`` on standard error.
    """


def warn_input(message: str, stacklevel: int = 3) -> None:
    """Issue an :class:`InputWarning` with a one-line ``message``.

    Parameters
    ----------
    message : str
        One line naming the file, column or key and what looks wrong.
    stacklevel : int
        Passed to :func:`warnings.warn` (3: the caller of the caller).
    """
    warnings.warn(" ".join(str(message).split()), InputWarning, stacklevel=stacklevel)
