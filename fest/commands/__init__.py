"""Commands: the ``fest`` subcommands (arguments, progress and printing only)."""
