"""Paths built from user input stay inside the directory they are meant for.

A scenario's ``meta.name`` is validated as a slug when it loads, but a path is also checked
where it is built (:func:`child`), so that no later change to the name's rules, no symlink
and no other input can send a write outside its directory.
"""

from __future__ import annotations

from pathlib import Path

from .errors import CrosscheckError

__all__ = ["PathError", "child", "is_inside"]


class PathError(CrosscheckError, ValueError):
    """A path built from user input that would lie outside its directory."""


def is_inside(root: str | Path, path: str | Path) -> bool:
    """True when ``path`` lies strictly inside ``root`` once both are resolved (symlinks
    and ``..`` followed), so ``root`` itself is not inside."""
    base = Path(root).resolve()
    target = Path(path).resolve()
    return target != base and target.is_relative_to(base)


def child(root: str | Path, *parts: str, what: str = "path") -> Path:
    """``root / parts...``; :class:`PathError` unless it lies strictly inside ``root``.

    ``what`` names the input in the message, e.g. ``"scenario name"``.
    """
    path = Path(root).joinpath(*parts)
    for part in parts:
        if not part or "\x00" in part or Path(part).is_absolute():
            raise PathError(f"{what} {part!r}: not a plain name inside {root}")
    if not is_inside(root, path):
        raise PathError(f"{what} {'/'.join(parts)!r}: would lie outside {root}")
    return path
