"""The book's commands: execute a notebook, build the HTML, digest datasets.

``python -m sbotlab.cli.book <command>`` runs ``sbotlab book-execute``, ``book-build`` and ``digest`` without the
engine's ``--world`` option, as ``workflow/rules/book.smk`` does."""
from __future__ import annotations

import sys

from sbotlab import cli

COMMANDS = {
    "execute": ("sbotlab.book.commands:execute_arguments", "execute one book notebook"),
    "build": ("sbotlab.book.commands:build_arguments", "build the book's HTML"),
    "digest": ("sbotlab.book.commands:digest_arguments", "content digests of datasets (compare two runs bitwise)"),
}


def main(argv=None) -> int:
    return cli.main(argv, commands=COMMANDS, prog="python -m sbotlab.cli.book", description=__doc__.splitlines()[0],
                    world=False)


if __name__ == "__main__":
    sys.exit(main())
