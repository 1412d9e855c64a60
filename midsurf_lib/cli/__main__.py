"""``python -m midsurf_lib.cli ...`` runs the ``midsurf`` command."""

import sys

from midsurf_lib.cli.main import main

if __name__ == "__main__":  # guarded: worker processes re-import the main module
    sys.exit(main())
