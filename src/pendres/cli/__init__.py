"""The ``pendres`` command line: a thin shell over the library."""
