"""The momtsp subcommands: demo, solve, train, reproduce (argument parsing and printing; the work is done below them)."""
