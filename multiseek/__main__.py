"""``python -m multiseek``: the ``multiseek`` command (``multiseek.cli``)."""

import sys

from multiseek.cli import main

sys.exit(main())
