"""The generated part of the documentation site: pages built from the code itself.

:mod:`arm_clac.docgen.commands` writes every ``arm-clac`` command with its options from the
argparse parsers of :mod:`arm_clac.cli`; :mod:`arm_clac.docgen.settings` writes every config
table and key, with its type, default and meaning, from the config dataclasses and their
``Attributes:`` docstring sections. ``docs/hooks.py`` (the MkDocs hook) adds both pages to
the site at build time, so neither can drift from the code; a key or an option without a
docstring entry (or help text) is a :class:`~arm_clac.errors.ArmClacError` that fails the
build (``mkdocs build --strict`` in ``.ci/run``).
"""

from arm_clac.docgen.commands import commands_page
from arm_clac.docgen.settings import settings_page

__all__ = ["commands_page", "settings_page"]
