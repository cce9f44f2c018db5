"""Import an optional dependency or raise `velscale.errors.MissingExtraError` naming the extra."""

from __future__ import annotations

import importlib
from types import ModuleType

from velscale.errors import MissingExtraError

#: pip distribution behind each importable module.
_DIST = {"pyarrow": "pyarrow", "pyulog": "pyulog", "pymavlink": "pymavlink"}


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import `module`; when it is missing, say which extra of velscale installs it.

    Parameters
    ----------
    module : str
        Module to import, e.g. ``"pyarrow.csv"``.
    extra : str
        The velscale extra that provides it (``"logs"`` or ``"mavlink"``).
    what : str
        What needs it, for the message (e.g. ``"reading a ULog"``).
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        top = module.split(".")[0]
        raise MissingExtraError(
            f"{what} needs {_DIST.get(top, top)}, which is not installed: "
            f"pip install 'velscale[{extra}]'"
        ) from exc
