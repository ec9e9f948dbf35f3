"""One module per CLI command (see fixedtime.cli)."""
