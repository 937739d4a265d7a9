"""``python -m longvil`` — the same as the ``longvil`` command."""

from longvil.cli import main

raise SystemExit(main())
