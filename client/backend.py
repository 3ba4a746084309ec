"""PEP 517 build backend of the stribeck-client distribution: setuptools, run on a staged tree.

Why a backend of its own: the distribution ships packages that live at the repository root, beside
this folder (the client and the wire models), and only those, while setuptools builds the project
of the folder it runs in. Each hook therefore copies this folder and :data:`SOURCES` into a
temporary tree, writes the service's version into ``VERSION`` there, and runs setuptools' own hook
in that tree. An unpacked sdist is such a tree already (it has a ``PKG-INFO``) and is built as it is.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import tomllib
from pathlib import Path

from setuptools import build_meta

HERE = Path(__file__).resolve().parent
REPOSITORY = HERE.parent

#: What the distribution ships, relative to the repository root: a package directory (its ``.py``
#: files, subpackages included) or one module file (e.g. a package's ``__init__.py`` alone). Add
#: here whatever the client or the wire models come to import; it must not import numerics.
SOURCES = (
    "stribeck_client",
    "schemas",
    # the resolvers' parameter definitions the wire models derive from (standard library only)
    "solvers/__init__.py",
    "solvers/parameters",
)


def stage(tree: Path) -> None:
    """Make ``tree``: this folder's build files, :data:`SOURCES` and ``VERSION``."""
    for name in ("pyproject.toml", "README.md", "MANIFEST.in", "backend.py"):
        tree.mkdir(parents=True, exist_ok=True)
        shutil.copy2(HERE / name, tree / name)
    for source in SOURCES:
        path = REPOSITORY / source
        modules = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        if not modules or not all(module.is_file() for module in modules):
            raise FileNotFoundError(f"client/backend.py SOURCES: {source!r} has no Python module in {REPOSITORY}")
        for module in modules:
            target = tree / module.relative_to(REPOSITORY)
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(module, target)
    with (REPOSITORY / "pyproject.toml").open("rb") as project:
        (tree / "VERSION").write_text(tomllib.load(project)["project"]["version"] + "\n")


@contextlib.contextmanager
def _in_build_tree():
    if (HERE / "PKG-INFO").is_file():  # an unpacked sdist: staged when it was made
        yield
        return
    previous = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="stribeck-client-") as temporary:
        tree = Path(temporary) / "stribeck-client"
        stage(tree)
        os.chdir(tree)
        try:
            yield
        finally:
            os.chdir(previous)


def _absolute(directory: str | None) -> str | None:
    # The frontend's directories are relative to where it called from, not to the staged tree.
    return None if directory is None else os.path.abspath(directory)


def get_requires_for_build_wheel(config_settings=None):
    with _in_build_tree():
        return build_meta.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_sdist(config_settings=None):
    with _in_build_tree():
        return build_meta.get_requires_for_build_sdist(config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    metadata_directory = _absolute(metadata_directory)
    with _in_build_tree():
        return build_meta.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    wheel_directory, metadata_directory = _absolute(wheel_directory), _absolute(metadata_directory)
    with _in_build_tree():
        return build_meta.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_sdist(sdist_directory, config_settings=None):
    sdist_directory = _absolute(sdist_directory)
    with _in_build_tree():
        return build_meta.build_sdist(sdist_directory, config_settings)
