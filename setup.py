"""Build of the two compiled modules (solvers/native/, one file per concept).

* ``solvers._native``: the resolvers' per-step arithmetic (solvers/native/*.cpp). Needs a C++17
  compiler and two header-only libraries: pybind11 and Eigen (the ``cmeel-eigen`` wheel, the
  packaging of Eigen that Pinocchio's wheels use). It compiles in seconds and knows no Pinocchio.
* ``solvers._kinematics``: the free-floating arm's kinematics against Pinocchio's C++ API
  (solvers/native/kinematics/*.cpp). Also needs Pinocchio's headers and ``libpinocchio_default``
  (the ``libpinocchio`` wheel, which ``pin`` installs at run time) and Boost's headers and
  ``libboost_serialization`` (``cmeel-boost``). It links against those libraries by name and finds
  them at run time already loaded by ``import pinocchio`` (solvers/model.py imports it first).

Everything else about the package is declared in pyproject.toml, whose ``[build-system] requires``
pins these build inputs; pip installs them into the build environment.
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


def cmeel_prefix(header: str, library: str, wheel: str) -> Path:
    """The first ``cmeel.prefix`` on sys.path with both ``include/<header>`` and ``lib/<library>``
    (a venv trimmed for run time keeps the library without the headers: not that one)."""
    for entry in sys.path:
        prefix = Path(entry or ".") / "cmeel.prefix"
        if (prefix / "include" / header).is_file() and (prefix / "lib" / library).is_file():
            return prefix
    raise RuntimeError(f"{header} and {library} not found in a cmeel prefix on sys.path: install {wheel} (pip)")


# One compiler process per core for each module's files (NPY_NUM_BUILD_JOBS overrides the count).
ParallelCompile("NPY_NUM_BUILD_JOBS").install()

# -O3 and no -ffast-math: the kernels rely on NaN comparing false (IEEE semantics). No fused
# multiply-adds either (-ffp-contract=off): the compiled step and loop must give the Python
# step's numbers bit for bit (numpy never fuses), on any target.
OPTIMISE = ["-O3", "-DNDEBUG", "-DEIGEN_MPL2_ONLY", "-ffp-contract=off"]

NATIVE_HEADERS = ["solvers/native/arrays.hpp", "solvers/native/floating_base.hpp", "solvers/native/kernels.hpp",
                  "solvers/native/command_step.hpp"]
#: The kernels one command step calls: compiled into both modules, so that solvers._kinematics'
#: loop calls the same code as solvers._native's functions (one source, two builds).
STEP_SOURCES = ["solvers/native/linalg.cpp", "solvers/native/qp_line.cpp", "solvers/native/diagnostics.cpp",
                "solvers/native/limits.cpp", "solvers/native/command_step.cpp"]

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
        "solvers/native/command_step.cpp",
    ],
    depends=NATIVE_HEADERS,
    include_dirs=[eigen_include()],
    cxx_std=17,
    extra_compile_args=OPTIMISE,
)

pinocchio = cmeel_prefix("pinocchio/multibody.hpp", "libpinocchio_default.so", "libpinocchio")
boost = cmeel_prefix("boost/version.hpp", "libboost_serialization.so", "cmeel-boost")
kinematics = Pybind11Extension(
    "solvers._kinematics",
    # load.cpp (the model's deserialisation, most of the compile time) compiles beside module.cpp.
    # loop.cpp runs a whole control loop on the kernels of STEP_SOURCES, compiled in here too.
    ["solvers/native/kinematics/module.cpp", "solvers/native/kinematics/load.cpp",
     "solvers/native/kinematics/loop.cpp", *STEP_SOURCES],
    depends=[*NATIVE_HEADERS, "solvers/native/kinematics/pinocchio.hpp", "solvers/native/kinematics/workspace.hpp"],
    include_dirs=[eigen_include(), str(pinocchio / "include"), str(boost / "include")],
    library_dirs=[str(pinocchio / "lib"), str(boost / "lib")],
    libraries=["pinocchio_default", "boost_serialization"],
    cxx_std=17,
    # Pinocchio's own compile definitions (its CMake targets pinocchio_headers and
    # pinocchio_default): the Boost.MPL limits its joint variant needs, and the extern templates
    # that make crba, computeFrameJacobian and integrate the library's compiled instances.
    define_macros=[
        ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
        ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
        ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
        ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
        ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
    ],
    extra_compile_args=OPTIMISE,
)

setup(ext_modules=[native, kinematics], cmdclass={"build_ext": build_ext})
