"""``python -m lola_sim.cli``: the ``lola-sim`` command without its console script."""

from lola_sim.cli.commands import main

raise SystemExit(main())
