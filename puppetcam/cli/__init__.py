"""The ``puppetcam`` console command: one subcommand module per job, each adding its own parser.

A subcommand module defines ``register(subparsers)``, which adds its parser and sets ``func`` to a
function taking the parsed arguments and returning an exit code. Packages built on puppetcam add commands the
same way through entry points in the ``puppetcam.commands`` group (the desktop app adds ``puppetcam app``), so
this package never imports them. A command whose parser sets ``compiles=True`` runs the compiled kernels; on
a machine that has not compiled them yet it says so first (:mod:`puppetcam.compiled`).
"""

from __future__ import annotations

import argparse
import logging
import sys

from .. import __version__
from ..fields import error_line
from . import batch, bench, blender_addon, calibrate, colours, demo, export, record, replay, shots, solve, synth
from .plugins import COMMANDS as PLUGIN_COMMANDS, register_plugins

# each module adds its subcommand; keep this list in the order --help shows them (the installed packages'
# commands come right after demo)
COMMANDS = [demo, record, calibrate, replay, batch, shots, solve, export, synth, colours, blender_addon, bench]


def build_parser():
    parser = argparse.ArgumentParser(
        prog="puppetcam",
        description="Keyframe 3D characters by posing a physical puppet in front of webcams.",
        epilog="Run 'puppetcam COMMAND --help' for the options of each command.",
    )
    parser.add_argument("--version", action="version", version=f"puppetcam {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv for debug output)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMANDS:
        module.register(sub)
        if module is demo:
            register_plugins(sub, PLUGIN_COMMANDS)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        if getattr(args, "compiles", False):  # the command runs the kernels: say why a first run waits
            from ..compiled import first_run_note
            note = first_run_note()
            if note:
                print(f"puppetcam {args.command}: {note}", file=sys.stderr, flush=True)
        return int(args.func(args) or 0)
    except BrokenPipeError:
        # output piped into `head` and closed early: not an error
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:
        # bad input (a FileFormatError is a ValueError): one clear line naming the file, field or device, no
        # traceback. Readers turn every fault of a file into a FileFormatError themselves; nothing broader is
        # caught here, so a bug still shows its traceback.
        print(f"puppetcam {args.command}: error: {error_line(exc)}", file=sys.stderr)
        return 2
