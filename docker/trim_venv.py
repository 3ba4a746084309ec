"""Remove build-time-only files from the image's venv and hard-link duplicate libraries.

Why: the Pinocchio wheels (cmeel) ship a whole C++ prefix — Boost/Eigen headers, static
archives, CMake package files, man pages — about 200 MB that nothing loads at run time. Wheels
cannot hold symlinks, so every shared library also appears as up to three identical copies
(libX.so, libX.so.N, libX.so.N.M.K); hard-linking them keeps every name the loader may ask for
while storing the bytes once. Runs in the builder stage; prints what it saved.

Usage: python trim_venv.py /opt/venv
"""

import hashlib
import os
import shutil
import sys
from pathlib import Path

# Directories (relative to the cmeel prefix) that only a C++ build against the wheel uses.
BUILD_ONLY_DIRS = ("include", "lib/cmake", "lib/pkgconfig", "share/doc", "share/man")
BUILD_ONLY_SUFFIXES = (".a",)


def tree_size(root: Path) -> int:
    """Bytes stored under root, counting each hard-linked inode once."""
    seen, total = set(), 0
    for path in root.rglob("*"):
        if path.is_file() and not path.is_symlink():
            stat = path.stat()
            if (stat.st_dev, stat.st_ino) not in seen:
                seen.add((stat.st_dev, stat.st_ino))
                total += stat.st_size
    return total


def remove_build_only_files(prefix: Path) -> None:
    for relative in BUILD_ONLY_DIRS:
        shutil.rmtree(prefix / relative, ignore_errors=True)
    for path in prefix.rglob("*"):
        if path.is_file() and path.suffix in BUILD_ONLY_SUFFIXES:
            path.unlink()


def hard_link_duplicate_libraries(lib_dir: Path) -> None:
    """Replace byte-identical shared libraries in lib_dir by hard links to one copy."""
    first_copy: dict[tuple[int, str], Path] = {}
    for path in sorted(lib_dir.glob("*.so*")):
        if not path.is_file() or path.is_symlink():
            continue
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        key = (path.stat().st_size, digest)
        if key in first_copy:
            path.unlink()
            os.link(first_copy[key], path)
        else:
            first_copy[key] = path


def main(venv: str) -> int:
    prefixes = list(Path(venv).glob("lib/python3*/site-packages/cmeel.prefix"))
    if not prefixes:
        print(f"trim_venv: no cmeel prefix under {venv}; nothing to do")
        return 0
    before = tree_size(Path(venv))
    for prefix in prefixes:
        remove_build_only_files(prefix)
        for lib_dir in ("lib", "lib64"):
            if (prefix / lib_dir).is_dir():
                hard_link_duplicate_libraries(prefix / lib_dir)
    after = tree_size(Path(venv))
    print(f"trim_venv: {before / 1e6:.0f} MB -> {after / 1e6:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
