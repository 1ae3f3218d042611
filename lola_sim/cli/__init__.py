"""The `lola-sim` command: argument parsing (args) and the subcommands (commands). Top layer."""

from lola_sim.cli.commands import main as main
