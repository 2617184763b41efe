"""``python -m streamreen`` runs the command line."""

import os
import sys

try:
    from ._cli import entry
except KeyboardInterrupt:  # Ctrl-C while the libraries load: nothing to finish yet
    print("interrupted", file=sys.stderr)
    os._exit(130)

entry()
