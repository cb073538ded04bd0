"""One rule for every user-given name that becomes part of a path, and one helper for the paths.

A scenario, hub, UA type, route, mitigation variant or experiment name ends up in a file or
folder name (``results/<scenario>/``, ``plans/<route>.plan``, ``mitigations/<variant>/``).  Each
must match :data:`SAFE_NAME`: a letter or digit, then letters, digits, ``-`` or ``_``, at most
64 characters in all; so no path separator, no ``..``, no leading dot or dash, no space and
nothing a shell or a file system reads differently.  The schema's patterns are this one
(``tests/test_names.py`` checks each), and the route reader applies it to the route file's
names.  :func:`child_path` is how library code turns a name into a path: it refuses one that
would leave its folder, whatever the name check upstream let through.
"""

from __future__ import annotations

import re
from pathlib import Path

#: The pattern of a name that becomes part of a path (JSON Schema / Python ``re`` syntax).
SAFE_NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$"
SAFE_NAME = re.compile(SAFE_NAME_PATTERN)
#: How the rule reads in an error message.
SAFE_NAME_RULE = ("a letter or digit, then letters, digits, '-' or '_' (at most 64 characters; no spaces, "
                  "dots, slashes or other characters)")


#: The stem :func:`child_path` accepts: a safe name, or one with single dots inside (the
#: pipeline's own ids, e.g. ``r0.5-1_d17`` of the ratio 0.5:1).
_STEM = re.compile(r"(?!.*\.\.)[A-Za-z0-9][A-Za-z0-9_.-]{0,127}")


class UnsafePathError(ValueError):
    """A name that would make a path outside its folder, or a character outside the safe set."""


def name_problem(name) -> str | None:
    """Why ``name`` cannot be part of a path (None when it can)."""
    if not isinstance(name, str):
        return f"expected a name (text), got {name!r} ({type(name).__name__})"
    if SAFE_NAME.fullmatch(name):
        return None
    return f"{name!r} is not a safe name; expected {SAFE_NAME_RULE}"


def child_path(folder, name: str, suffix: str = "") -> Path:
    """``folder / (name + suffix)``, refused unless ``name`` is a safe name (single dots allowed
    inside) and the result is a direct child of ``folder`` (after resolving links and ``..``)."""
    if not isinstance(name, str) or not _STEM.fullmatch(name):
        raise UnsafePathError(f"{Path(folder)}: {name!r} cannot be a file name there; expected {SAFE_NAME_RULE}")
    folder = Path(folder)
    path = folder / f"{name}{suffix}"
    if path.resolve().parent != folder.resolve():
        raise UnsafePathError(f"{path}: lies outside its folder {folder}")
    return path
