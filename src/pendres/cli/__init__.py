"""The ``pendres`` command line: a thin shell over the library."""

from .. import _started_as_pendres

if _started_as_pendres():
    from .. import interrupt as _interrupt
    _interrupt.cli_process()
