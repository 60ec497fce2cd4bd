"""`python -m chronoenv ...`: the `chronoenv` command."""

import sys

from chronoenv.app.cli import main

sys.exit(main())
