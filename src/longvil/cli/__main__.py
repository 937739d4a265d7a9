"""``python -m longvil.cli``."""

import sys

from longvil.cli import main

sys.exit(main())
