"""``python -m momtsp_env.examples [NAME ...]``: the path of each shipped example (all of them without NAME)."""

import sys

from momtsp_env.examples import names, path


def main(argv: list[str]) -> int:
    try:
        for name in argv or names():
            print(path(name))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
