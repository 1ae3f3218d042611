"""``python -m lola_sim.findings``: measure the paper's findings and print (or write) the report."""

import sys

from .report import main

sys.exit(main())
