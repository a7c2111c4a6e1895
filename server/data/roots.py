"""Paths a remote caller may name: only inside the configured data roots, never outside.

A path is resolved the way the operating system will open it (``..`` collapsed, symlinks
followed) before it is checked, so neither ``../../etc`` nor a symlink inside a root that
points elsewhere gets out. Paths outside the roots are refused whether or not they exist, so
the error says nothing about the rest of the filesystem.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


class OutsideRootsError(PermissionError):
    """The path resolves outside every data root."""


def _inside(path: Path, roots: Sequence[Path]) -> bool:
    return any(path == root or path.is_relative_to(root) for root in roots)


def resolve_under_roots(raw: str, roots: Sequence[Path]) -> Path:
    """The real path of ``raw`` (absolute, or relative to the first root holding it).

    Raises ``ValueError`` for an empty or malformed path, ``OutsideRootsError`` when it is
    outside every root, ``FileNotFoundError`` when it is inside but does not exist.
    """
    if not raw or not raw.strip():
        raise ValueError("path is empty")
    if "\x00" in raw:
        raise ValueError("path contains a NUL byte")
    if not roots:
        raise OutsideRootsError("no data roots are configured (SIDEWALK_DATA_ROOTS)")
    real_roots = [Path(r).resolve() for r in roots]
    given = Path(raw).expanduser() if raw.startswith("~") else Path(raw)
    candidates = [given] if given.is_absolute() else [root / given for root in real_roots]
    inside: list[Path] = []
    for candidate in candidates:
        real = candidate.resolve()  # non-strict: collapses .. and follows existing symlinks
        if _inside(real, real_roots):
            inside.append(real)
    if not inside:
        msg = f"'{raw}' is outside the data roots ({', '.join(map(str, real_roots))})"
        raise OutsideRootsError(msg)
    for real in inside:
        if real.exists():
            return real
    msg = f"'{raw}' does not exist under the data roots ({', '.join(map(str, real_roots))})"
    raise FileNotFoundError(msg)
