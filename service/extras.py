"""The optional extras of the stribeck distribution, and the one error an absent one raises.

Answering a resolve, a simulation in JSON or CSV, or a sweep needs neither extra; two output
formats do: PNG figures need matplotlib (``stribeck[plots]``), Parquet tables need pyarrow
(``stribeck[parquet]``). The modules that draw or write them import the library through
:func:`import_extra` at the point of use, so the service starts, serves its OpenAPI document and
dashboard and answers everything else without them. A route whose format needs an absent extra
answers 501 with a problem naming the extra to install (:class:`MissingExtra`); the CLI prints the
same sentence as one line and exits with status 2.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

from .problems import ServiceError

#: extra -> (the library it installs, what needs it)
EXTRAS = {
    "plots": ("matplotlib", "PNG figures"),
    "parquet": ("pyarrow", "Parquet tables"),
}


class MissingExtra(ServiceError):
    """An output whose library, from an optional extra, is not installed here: HTTP 501."""

    def __init__(self, extra: str, field: str = ""):
        library, needs_it = EXTRAS[extra]
        super().__init__(501, f"{needs_it} need {library}, which is not installed: pip install 'stribeck[{extra}]'",
                         field=field, code="extra_not_installed")
        self.extra = extra


def installed(extra: str) -> bool:
    """Whether the extra's library can be imported. Found, not imported: importing matplotlib costs
    about 0.4 s of CPU, which a check before a run should not pay."""
    try:
        return importlib.util.find_spec(EXTRAS[extra][0]) is not None
    except (ImportError, ValueError):  # a finder that refuses it; a module without a spec
        return False


def require(extra: str, field: str = "") -> None:
    """Raise :class:`MissingExtra` (naming ``field``) unless the extra is installed: a request is
    refused before its work starts, not after a whole simulation."""
    if not installed(extra):
        raise MissingExtra(extra, field)


def import_extra(extra: str, module: str | None = None) -> ModuleType:
    """``import module`` (default: the extra's library), or :class:`MissingExtra` when it is absent."""
    try:
        return importlib.import_module(module or EXTRAS[extra][0])
    except ImportError as exc:
        raise MissingExtra(extra) from exc
