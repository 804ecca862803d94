"""``python -m harness.cli``: the console script."""

import sys

from harness.cli.commands import console_main

sys.exit(console_main())
