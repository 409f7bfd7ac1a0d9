"""The one error type for user mistakes: the CLI prints its message on one line and exits 2."""


class SimlidarError(ValueError):
    """Bad user input (a file, a field, a name). The message names the file/field and what was expected."""


def fail(source: str, field: str | None, expected: str) -> SimlidarError:
    """Build a SimlidarError reading ``source: field: expected`` (field may be None)."""
    where = f"{source}: {field}" if field else str(source)
    return SimlidarError(f"{where}: {expected}")
