"""The exit codes of the ``pendres`` command, one table for the shell and the library.

A leaf module: the command line (``cli/``), ``batch`` (which reads its runs' codes) and the
interrupt handling name these, and nothing here imports anything.
"""

from __future__ import annotations

#: Exit code of a failing verdict (``verify``: a state not confirmed; ``batch``: some runs failed).
EXIT_VERDICT = 1
#: Exit code of bad input (usage, scene keys, options, output paths): nothing was computed.
EXIT_USAGE = 2
#: Exit code of a run that stopped before time.end (what was computed is still written).
EXIT_INCOMPLETE = 3
#: Exit code of an output that could not be written after the work (full disk, a target that
#: may not be replaced): one line; the target is as it was and no temporary file is left.
EXIT_WRITE = 4
#: Exit code after Ctrl-C (128 + SIGINT); SIGTERM and SIGHUP give 128 + their number (143, 129).
EXIT_INTERRUPTED = 130
