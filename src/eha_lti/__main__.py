"""``python -m eha_lti``: the same as the ``eha-lti`` command."""

import sys

from .cli import main

sys.exit(main())
