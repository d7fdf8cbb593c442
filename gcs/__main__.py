"""``python -m gcs`` is ``sar-gcs``."""

import sys

from gcs.cli import main

sys.exit(main())
