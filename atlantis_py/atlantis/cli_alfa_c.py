"""The C target of the command line: ``atlantis alfa compile FILE --target c -o DIR`` writes the
generated C, ``atlantis alfa check FILE --target c`` prints its footprint.

``atlantis.cli`` wires these in: :func:`add_compile_command` adds the ``compile`` sub-command,
:func:`add_target_option` the ``--target`` option of ``check``, and :func:`check_target` runs a
``check`` that asked for a target.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from atlantis.errors import AtlantisError

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())

#: The targets a program compiles to.
TARGETS = ("c",)


class TargetError(AtlantisError):
    """A compile target cannot be written: a bad output folder or prefix."""


def add_target_option(check: argparse.ArgumentParser) -> None:
    """Adds ``--target`` to ``atlantis alfa check``."""
    check.add_argument(
        "--target",
        choices=TARGETS,
        help="instead of the report, translate to this target and print its footprint: bytes "
        "of state and of the step function's code, for the host (cc -Os) and, where "
        "arm-none-eabi-gcc is installed, a Cortex-M4",
    )


def add_compile_command(alfa_commands: Any) -> None:
    """Adds ``atlantis alfa compile`` to the ``alfa`` sub-commands."""
    from atlantis.cli import PROGRAM_HELP

    compile_ = alfa_commands.add_parser(
        "compile",
        help="translate a program to C for a microcontroller",
        description=(
            "Translate FILE to one freestanding C99 file and its header, PREFIX.c and PREFIX.h "
            "in DIR: a struct holding all state, PREFIX_init and PREFIX_step. Compile them with "
            "-std=c99 -ffp-contract=off and without -ffast-math to get the Rust runtime's "
            "results bit for bit (docs/alfa.md, The C back end)."
        ),
    )
    compile_.add_argument("file", metavar="FILE", help=PROGRAM_HELP)
    compile_.add_argument("--target", choices=TARGETS, default="c", help="the target (c)")
    compile_.add_argument(
        "-o", "--out", required=True, metavar="DIR", help="the folder to write the files into"
    )
    compile_.add_argument(
        "--prefix", help="the prefix of every C name (a C identifier; default: the file's stem)"
    )
    compile_.set_defaults(handler=cmd_compile)


def cmd_compile(args: argparse.Namespace) -> int:
    """``atlantis alfa compile``: writes PREFIX.h and PREFIX.c; prints their paths."""
    from atlantis import alfa_c
    from atlantis.cli import EXIT_OK, _compile
    from atlantis.resources import resolve

    path = resolve("program", args.file)
    program = _compile(path)
    generated = program.to_c(args.prefix)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise TargetError(f"{out}: not a folder")
    try:
        header, source = alfa_c.write_c(generated, out)
    except OSError as err:
        raise TargetError(f"{out}: cannot write the C files ({err.strerror})") from None
    print(header)
    print(source)
    return int(EXIT_OK)


def check_target(program: Any, path: Path, target: str) -> int:
    """``atlantis alfa check --target c``: translates and prints the footprint."""
    from atlantis import alfa_c
    from atlantis.cli import EXIT_OK

    if target != "c":
        raise TargetError(f"unknown target `{target}`; expected one of {', '.join(TARGETS)}")
    generated = program.to_c()
    print(alfa_c.format_footprint(str(path), generated, alfa_c.footprint(generated)))
    return int(EXIT_OK)
