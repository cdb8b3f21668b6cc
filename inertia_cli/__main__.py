"""``python -m inertia_cli`` runs the ``inertia`` command."""

import sys

from .cli import main

if __name__ == "__main__":  # not when a spawned helper process imports the parent's main module
    sys.exit(main())
