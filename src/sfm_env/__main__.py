"""``python -m sfm_env`` is the ``sfm-env`` command."""
import sys

from .cli import main

sys.exit(main())
