"""One module per ``sbtwb`` subcommand; see :mod:`sbtwb_sim.cli` for the protocol."""
