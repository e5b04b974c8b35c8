"""The ``hephaestos`` command line.

Each command is a thin shell over the Python API: it parses options, calls
the library and turns errors into one clear message and exit code 1 (2 for a
usage error, as click does). Heavy imports happen inside the commands.
"""

from __future__ import annotations

import click


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hephaestos")
def main() -> None:
    """Hephaestos: knowledge-based survey of low-contrast line drawings."""
