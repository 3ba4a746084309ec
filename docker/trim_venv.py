"""Remove build-time-only files from the image's venv, strip its shared objects and hard-link
duplicate libraries.

Why: the Pinocchio wheels (cmeel) ship a whole C++ prefix — Boost/Eigen headers, static
archives, CMake package files, man pages — about 200 MB that nothing loads at run time. numpy and
scipy ship their own test suites (about 50 MB) inside the packages. Most compiled modules keep
their full symbol tables (Pinocchio's bindings alone carry 23 MB of them), which only a debugger
reads: ``strip --strip-unneeded`` keeps the dynamic symbols the loader uses. Wheels cannot hold
symlinks, so every shared library also appears as up to three identical copies (libX.so,
libX.so.N, libX.so.N.M.K); hard-linking them keeps every name the loader may ask for while storing
the bytes once. Runs in the builder stage; prints what it saved.

Stripping is checked, not trusted: a stripped file is kept only if the dynamic loader would see
exactly what it saw before (program headers and dynamic section). Files patchelf edited fail
that test and stay as they were, as do the libraries auditwheel vendored (``*.libs/``).

Usage: python trim_venv.py /opt/venv
"""

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

# Directories (relative to the cmeel prefix) that only a C++ build against the wheel uses.
BUILD_ONLY_DIRS = ("include", "lib/cmake", "lib/pkgconfig", "share/doc", "share/man")
BUILD_ONLY_SUFFIXES = (".a",)
# Test suites shipped inside packages (numpy/**/tests, scipy/**/tests, ...): nothing imports them.
TEST_SUITE_DIR = "tests"
ELF_MAGIC = b"\x7fELF"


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


def remove_test_suites(site: Path) -> None:
    for path in sorted(site.rglob(TEST_SUITE_DIR), key=lambda p: len(p.parts)):
        if path.is_dir() and not path.is_symlink() and path.parent.joinpath("__init__.py").is_file():
            shutil.rmtree(path, ignore_errors=True)


def shared_objects(site: Path) -> list[Path]:
    """ELF shared objects under site, outside auditwheel's vendored ``*.libs`` directories."""
    found = []
    for path in sorted(site.rglob("*.so*")):
        if not path.is_file() or path.is_symlink():
            continue
        if any(part.endswith(".libs") for part in path.relative_to(site).parts):
            continue
        with path.open("rb") as head:
            if head.read(4) == ELF_MAGIC:
                found.append(path)
    return found


def loader_view(readelf: str, path: Path) -> str:
    """What the dynamic loader reads of an ELF file: its program headers and dynamic section."""
    return "".join(subprocess.run([readelf, "--wide", flag, str(path)], capture_output=True, text=True,
                                  check=True).stdout for flag in ("--program-headers", "--dynamic"))


def strip_shared_objects(site: Path) -> None:
    """``strip --strip-unneeded`` each shared object, keeping the stripped copy only when the loader
    sees exactly what it saw before (same segments, same dynamic section). Files that patchelf
    edited (auditwheel moves their dynamic section into a segment of its own at the end) fail
    that test, since strip rewrites that segment: they are kept as they are."""
    strip, readelf = shutil.which("strip"), shutil.which("readelf")
    if strip is None or readelf is None:
        print("trim_venv: no strip/readelf (binutils) here; shared objects are left as they are")
        return
    stripped = kept = 0
    for path in shared_objects(site):
        candidate = path.with_name(path.name + ".stripped")
        subprocess.run([strip, "--strip-unneeded", "-o", str(candidate), str(path)], check=True)
        if loader_view(readelf, candidate) == loader_view(readelf, path):
            shutil.copymode(path, candidate)
            os.replace(candidate, path)
            stripped += 1
        else:
            candidate.unlink()
            kept += 1
    print(f"trim_venv: stripped {stripped} shared objects; {kept} kept as they were (strip would move their segments)")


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
    root = Path(venv)
    sites = list(root.glob("lib/python3*/site-packages"))
    before = tree_size(root)
    for site in sites:
        prefixes = list(site.glob("cmeel.prefix"))
        for prefix in prefixes:
            remove_build_only_files(prefix)
        remove_test_suites(site)
        # Strip before hard-linking: strip rewrites a file, which would split a hard link again.
        strip_shared_objects(site)
        for prefix in prefixes:
            for lib_dir in ("lib", "lib64"):
                if (prefix / lib_dir).is_dir():
                    hard_link_duplicate_libraries(prefix / lib_dir)
    after = tree_size(root)
    print(f"trim_venv: {before / 1e6:.0f} MB -> {after / 1e6:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
