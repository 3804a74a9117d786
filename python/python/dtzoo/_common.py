"""What the package's modules share: how a value is written as a CLI option, and
where the data folder is."""
import os


def option_value(value):
    """A value as dtzoo's options take it (``true``/``false`` for a bool)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def data_dir(given=None):
    """The data folder: ``given``, else ``$DTZOO_DATA``, else ``data`` (as the CLI)."""
    return str(given or os.environ.get("DTZOO_DATA", "data"))
