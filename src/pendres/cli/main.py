"""Entry point: a click group whose commands are imported only when run.

Keeping the command modules (and so numpy, numba, h5py, matplotlib) out of
the start-up path keeps ``pendres --help`` fast.
"""

from __future__ import annotations

from importlib import import_module

import click

from .. import __version__
from .common import OneLineUsage

#: command name -> (module in pendres.cli, one-line summary shown by --help)
COMMANDS = {
    "simulate": ("simulate", "Integrate the full equations of motion (13)-(14)."),
    "modulate": ("modulate", "Integrate the slow flow (44)-(47); --compare measures E_j against the full ODE."),
    "steady": ("steady", "Every steady state of the slow flow and its stability (Fig. 3)."),
    "sweep": ("sweep", "Frequency-response curves: branches, stability and folds (Figs. 4-6)."),
    "map": ("map", "Two-parameter map of the number of steady and stable states."),
    "curves": ("curves", "Fold and Hopf curves in two parameters with their cusp, BT, ... points."),
    "verify": ("verify", "Run the slow flow's steady states in the full equations; confirm or refute them."),
    "batch": ("batch", "Run a command over a grid of scenes (manifest), resumable, in parallel."),
    "warmup": ("warmup", "Compile every kernel now, once per machine (CI images, clusters)."),
    "resonances": ("resonances", "Every resonance condition, the scene's distance from it, the model covering it."),
}


class LazyGroup(OneLineUsage, click.Group):
    def list_commands(self, ctx):
        return list(COMMANDS)

    def get_command(self, ctx, name):
        if name not in COMMANDS:
            return None
        module = import_module(f".{COMMANDS[name][0]}", __package__)
        return getattr(module, "command")

    def format_commands(self, ctx, formatter):
        rows = [(name, summary) for name, (_, summary) in COMMANDS.items()]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="pendres")
def cli():
    """pendres: resonance analysis of a kinematically excited spring pendulum.

    Every command reads one YAML scene (see configs/ for the paper's figures).
    """


if __name__ == "__main__":  # pragma: no cover
    cli()
