"""Bytes each Python distribution takes in the image's venv, largest first, as a Markdown table.

Run inside the image (it has no pip; this reads importlib.metadata), from the repository root:
    podman run --rm -i --entrypoint python IMAGE - < docker/image_sizes.py
A file counts once however many hard links it has (docker/trim_venv.py links duplicate libraries)
and belongs to the distribution whose RECORD lists it; bytecode compiled after the install belongs
with its source; anything else is named by the top-level directory it lies in.
"""

import os
import sys
import sysconfig
from importlib import metadata
from pathlib import Path

SITE = Path(sysconfig.get_paths()["purelib"])
VENV = Path(sys.prefix)


def inode(path: Path) -> tuple[int, int]:
    stat = path.stat()
    return stat.st_dev, stat.st_ino


def owner_of(path: Path, owners: dict[Path, str]) -> str:
    if path in owners:
        return owners[path]
    if path.parent.name == "__pycache__":  # module.cpython-311.pyc -> ../module.py
        source = path.parent.parent / (path.name.split(".", 1)[0] + ".py")
        if source in owners:
            return owners[source]
    if path.is_relative_to(SITE):
        return f"(no distribution) {path.relative_to(SITE).parts[0]}"
    return f"(venv) {path.relative_to(VENV).parts[0]}/"


def main() -> int:
    owners = {Path(dist.locate_file(file)).resolve(): dist.metadata["Name"]
              for dist in metadata.distributions() for file in dist.files or []}
    sizes: dict[str, int] = {}
    seen: set[tuple[int, int]] = set()
    for root, _, files in os.walk(VENV):
        for name in files:
            path = Path(root, name)
            if path.is_symlink() or inode(path) in seen:
                continue
            seen.add(inode(path))
            label = owner_of(path.resolve(), owners)
            sizes[label] = sizes.get(label, 0) + path.stat().st_size
    total = sum(sizes.values())
    print("| distribution | MB |\n|---|---:|")
    for label, size in sorted(sizes.items(), key=lambda item: -item[1]):
        if size >= 0.5e6:
            print(f"| {label} | {size / 1e6:.1f} |")
    small = [size for size in sizes.values() if size < 0.5e6]
    print(f"| {len(small)} others, under 0.5 MB each | {sum(small) / 1e6:.1f} |")
    print(f"| **{VENV} in all** | **{total / 1e6:.1f}** |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
