"""Subcommands of the ``multiseek`` command line, one module each."""
