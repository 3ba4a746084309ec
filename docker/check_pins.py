"""Fail the image build when an installed distribution is not pinned by docker/constraints.txt.

Why: constraints only constrain what they list. A dependency added to pyproject.toml after the
constraints were generated would install at whatever version the index serves that day, and the
image would silently stop being reproducible. This turns that into a build error that says how
to regenerate the pins (docker/lock.sh).

Usage: python check_pins.py docker/constraints.txt    (run inside the image's venv)
"""

import re
import sys
from importlib import metadata


def canonical(name: str) -> str:
    """PEP 503 normalised project name: case-insensitive, runs of -_. are one '-'."""
    return re.sub(r"[-_.]+", "-", name).lower()


def read_pins(path: str) -> dict[str, str]:
    pins = {}
    with open(path, encoding="utf-8") as lines:
        for line in lines:
            line = line.split("#", 1)[0].strip()
            if "==" in line:
                name, version = line.split("==", 1)
                pins[canonical(name.split("[", 1)[0])] = version.strip()
    return pins


def main(constraints_path: str) -> int:
    pins = read_pins(constraints_path)
    problems = []
    for dist in metadata.distributions():
        name = canonical(dist.metadata["Name"])
        if name not in pins:
            problems.append(f"{name}=={dist.version} is installed but not pinned")
        elif pins[name] != dist.version:
            problems.append(f"{name}=={dist.version} is installed but pinned to {pins[name]}")
    if problems:
        print(f"check_pins: {constraints_path} does not pin what the image installs:", file=sys.stderr)
        for problem in sorted(problems):
            print(f"  {problem}", file=sys.stderr)
        print("regenerate the pins: docker/lock.sh (after reinstalling the venv)", file=sys.stderr)
        return 1
    print("check_pins: every installed distribution is pinned, at its pinned version")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
