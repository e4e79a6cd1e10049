"""The command line: the typer app, terminal output, and the packaged reproduction."""
