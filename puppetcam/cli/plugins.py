"""Commands that installed packages add to ``puppetcam`` through entry points, so the core never imports them.

Group ``puppetcam.commands``: each entry point is a ``register(subparsers)`` adding a subcommand (the desktop
app adds ``puppetcam app``). Group ``puppetcam.bench``: the same for a benchmark under ``puppetcam bench``.
"""

from __future__ import annotations

from importlib.metadata import entry_points

COMMANDS = "puppetcam.commands"
BENCHMARKS = "puppetcam.bench"


def register_plugins(subparsers, group):
    """Call every ``register`` of the entry points in ``group`` with ``subparsers`` (in name order)."""
    for ep in sorted(entry_points(group=group), key=lambda e: e.name):
        ep.load()(subparsers)
