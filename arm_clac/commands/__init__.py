"""Subcommands of the ``arm-clac`` CLI, one module each (``add_parser``, ``run``)."""
