"""The ``shoal`` console script: the same command line as the Rust binary."""

import sys

from . import _shoal


def main() -> None:
    """Runs ``shoal`` on ``sys.argv[1:]`` and exits with its status."""
    sys.stdout.flush()
    sys.exit(_shoal.cli(sys.argv[1:]))


if __name__ == "__main__":
    main()
