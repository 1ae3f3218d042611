"""``python -m lola_sim.cli``: the ``lola-sim`` command without its console script (the same entry point,
:func:`lola_sim.cli.main`, so that signals are handled before the command line's modules import)."""

from lola_sim.cli import main

raise SystemExit(main())
