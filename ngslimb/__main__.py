"""``python -m ngslimb`` is the ``ngslimb`` command."""

import sys

from .cli import main

sys.exit(main())
