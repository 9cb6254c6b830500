"""``python -m arm_clac`` runs the CLI."""

import sys

from arm_clac.cli import main

sys.exit(main())
