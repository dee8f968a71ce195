"""The one error type that scarp's library code raises.

Its message is written for the user: it names the file or argument at fault
and says what to do. Only the command-line layer turns it into an exit code.
"""


class ScarpError(Exception):
    """Bad input or usage that the user can fix; the message says how."""


def one_line(error: BaseException, limit: int = 200) -> str:
    """A library's error message on one line, cut to ``limit`` characters, to quote in a ScarpError."""
    text = " ".join(str(error).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."
