"""Build of the one compiled module, ``solvers._native`` (solvers/native/*.cpp, one file per concept).

Everything else about the package is declared in pyproject.toml. The extension needs a C++17
compiler and two header-only libraries that pip installs into the build environment from PyPI
(pyproject.toml ``[build-system] requires``): pybind11 and Eigen (the ``cmeel-eigen`` wheel, the
packaging of Eigen that Pinocchio's wheels use).
"""

from __future__ import annotations

import sys
from pathlib import Path

from pybind11.setup_helpers import ParallelCompile, Pybind11Extension, build_ext
from setuptools import setup


def eigen_include() -> str:
    """The directory holding ``Eigen/Dense``: cmeel-eigen's, else a system Eigen."""
    candidates = [Path(entry) / "cmeel.prefix" / "include" / "eigen3" for entry in sys.path if entry]
    candidates += [Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3")]
    for candidate in candidates:
        if (candidate / "Eigen" / "Dense").is_file():
            return str(candidate)
    raise RuntimeError("Eigen headers not found: install cmeel-eigen (pip) or libeigen3-dev (apt)")


# One compiler process per core for the concept files (NPY_NUM_BUILD_JOBS overrides the count).
ParallelCompile("NPY_NUM_BUILD_JOBS").install()

native = Pybind11Extension(
    "solvers._native",
    # module.cpp holds PYBIND11_MODULE; each other file registers one concept's functions.
    [
        "solvers/native/module.cpp",
        "solvers/native/model.cpp",
        "solvers/native/linalg.cpp",
        "solvers/native/gpm.cpp",
        "solvers/native/qp_line.cpp",
        "solvers/native/diagnostics.cpp",
        "solvers/native/servo.cpp",
        "solvers/native/limits.cpp",
        "solvers/native/preview.cpp",
    ],
    depends=["solvers/native/arrays.hpp"],
    include_dirs=[eigen_include()],
    cxx_std=17,
    # -O3 and no -ffast-math: the kernels rely on NaN comparing false (IEEE semantics).
    extra_compile_args=["-O3", "-DNDEBUG", "-DEIGEN_MPL2_ONLY"],
)

setup(ext_modules=[native], cmdclass={"build_ext": build_ext})
