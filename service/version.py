"""The installed version of stribeck, for ``--version`` and the OpenAPI document."""

from __future__ import annotations

from importlib import metadata


def package_version() -> str:
    """The version pip installed (pyproject.toml's), or "unknown" when run from a bare checkout."""
    try:
        return metadata.version("stribeck")
    except metadata.PackageNotFoundError:
        return "unknown"
