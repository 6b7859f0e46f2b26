"""``python -m tdcr_sys.cli``: the same as the ``tdcr-sys`` command."""

import sys

from tdcr_sys.cli.main import main

sys.exit(main())
