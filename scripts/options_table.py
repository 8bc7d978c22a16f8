"""The README's table of command-line options, generated from the click commands.

    python scripts/options_table.py            # print the table
    python scripts/options_table.py --write    # rewrite it in README.md, between the markers

One row per option and meaning: the commands that share an option with the same help text
share a row, so a meaning that differs between commands is visible as a second row.
``tests/test_readme.py`` checks that the README holds exactly this table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
BEGIN, END = "<!-- options-table: scripts/options_table.py -->", "<!-- /options-table -->"


def commands() -> dict[str, click.Command]:
    from pendres.cli.main import COMMANDS, cli
    return {name: cli.get_command(None, name) for name in COMMANDS}


def _names(p: click.Option) -> str:
    flags = sorted(p.opts, key=lambda o: (not o.startswith("--"), o)) + list(p.secondary_opts)
    return ", ".join(f"`{f}`" for f in flags)


def _help(p: click.Option) -> str:
    text = " ".join((p.help or "").split())
    if p.show_default and p.default not in (None, False, ()):
        text += f" Default: {p.default}."
    return text.replace("|", "\\|")


def rows() -> list[tuple[str, str, str]]:
    """(option names, commands, help) in the order the options first appear."""
    groups: dict[tuple[str, str], list[str]] = {}
    for name, cmd in commands().items():
        for p in cmd.params:
            if isinstance(p, click.Option) and not p.hidden:
                groups.setdefault((_names(p), _help(p)), []).append(name)
    return [(names, ", ".join(cmds), text) for (names, text), cmds in groups.items()]


def table() -> str:
    lines = ["| option | commands | meaning |", "|---|---|---|"]
    lines += [f"| {n} | {c} | {h} |" for n, c, h in rows()]
    return "\n".join(lines)


def readme_table(text: str) -> str | None:
    if BEGIN not in text or END not in text:
        return None
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def main(argv) -> int:
    if "--write" in argv:
        text = README.read_text(encoding="utf-8")
        if readme_table(text) is None:
            print(f"README.md has no {BEGIN} ... {END} markers", file=sys.stderr)
            return 2
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        README.write_text(f"{head}{BEGIN}\n{table()}\n{END}{tail}", encoding="utf-8")
        return 0
    print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
