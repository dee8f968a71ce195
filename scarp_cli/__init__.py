"""The ``scarp`` command line: thin typer commands over :mod:`scarp`."""
