"""``python -m firmware_model.targets``: a target's settings for a Makefile (examples/Makefile).

    python -m firmware_model.targets list
    python -m firmware_model.targets get TARGET cc|cflags|emulator|startup|ldscript|title
    python -m firmware_model.targets support TARGET DIR      # write the start-up file and linker script
"""
from __future__ import annotations

import sys

from . import get, names


def main(argv) -> int:
    try:
        if argv[:1] == ["list"]:
            print("\n".join(names()))
            return 0
        if len(argv) == 3 and argv[0] == "get":
            t = get(argv[1])
            value = {"cc": t.prefix + "gcc", "cflags": " ".join(t.cflags), "emulator": " ".join(t.emulator),
                     "startup": t.startup_file, "ldscript": t.linker_file, "title": t.title}.get(argv[2])
            if value is None:
                raise ValueError(f"unknown key {argv[2]!r}; choose cc, cflags, emulator, startup, ldscript, title")
            print(value)
            return 0
        if len(argv) == 3 and argv[0] == "support":
            for path in get(argv[1]).support(argv[2]):
                print(path)
            return 0
        raise ValueError("usage: python -m firmware_model.targets list | get TARGET KEY | support TARGET DIR")
    except ValueError as exc:
        print(f"firmware_model.targets: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
