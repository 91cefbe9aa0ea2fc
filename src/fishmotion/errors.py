"""The one error type users see: bad input, reported as one line and exit status 2 by the CLI."""


class FishmotionError(ValueError):
    """Bad input from the user (unknown name, value out of range, malformed file).

    The message is one line that names the offending input; the CLI prints it and exits 2.
    """
