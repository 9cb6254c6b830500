"""``python -m arm_clac`` runs the CLI."""

from arm_clac.cli import entry

entry()
