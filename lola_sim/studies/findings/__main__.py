"""``python -m lola_sim.studies.findings``: measure the paper's findings and print (or write) the report."""

import sys

from lola_sim.studies.findings.report import main

sys.exit(main())
