"""`python -m chronoenv ...`: the `chronoenv` command."""

import sys

from chronoenv.cli import main

sys.exit(main())
