"""MkDocs hook: add the generated pages (commands, configuration, changelog) to the site.

The pages come from :mod:`arm_clac.docgen` and ``CHANGELOG.md`` at build time, so they
cannot drift from the code. A config key without a docstring entry, or a command option
without help, stops the build with one line naming it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

from arm_clac.docgen import commands_page, settings_page
from arm_clac.errors import ArmClacError

ROOT = Path(__file__).resolve().parent.parent


def on_files(files: Files, config: Any) -> Files:
    """Add ``reference/commands.md``, ``reference/config.md`` and ``changelog.md``."""
    try:
        pages = {
            "reference/commands.md": commands_page(),
            "reference/config.md": settings_page(),
        }
    except ArmClacError as exc:
        raise PluginError(f"generated reference: {exc}") from None
    pages["changelog.md"] = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    for path, content in pages.items():
        files.append(File.generated(config, path, content=content))
    return files
