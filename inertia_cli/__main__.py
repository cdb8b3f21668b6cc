"""``python -m inertia_cli`` runs the ``inertia`` command."""

import sys

from .cli import main

sys.exit(main())
