"""``python -m curiobot``: the same as the ``curiobot`` command."""

import sys

from curiobot.cli import main

sys.exit(main())
