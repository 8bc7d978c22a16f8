"""Every shell command the README shows (and the commands in the header comments of
``configs/*.yaml``) runs: a documented example that fails is a failing test.

What counts as a command (:func:`documented_commands`):

- every line of a fenced ```` ```sh ```` block (a ``for`` ... ``done`` loop is one command);
- every line indented by four spaces that starts with ``pendres`` or ``python3 -c`` (with
  its continuation lines, ``\\`` at the end);
- every inline code span that starts with ``pendres COMMAND`` and names a file in
  ``configs/`` -- spans with ``[``, ``…`` or a capitalised placeholder (``SCENE``) are
  synopses, not commands;
- every comment line ``#   pendres ...`` of a shipped scene or manifest.

How they are run (:func:`run`): in one temporary folder holding a copy of ``configs/``, in
README order (the ``python3 -c`` line reads the batch's ``study.h5``). ``pendres`` lines go
through the click command in this process (the compiled kernels load once); lines with a
pipe or a loop go through ``bash`` with this venv's ``pendres`` first on PATH. Installing
(``python3 -m pip install``) and this suite itself (``python3 -m pytest``) are not run.

Scaled down by one fixed rule: :data:`SCALE` appends options per command (click keeps the
last value of an option, so an appended ``--num 11`` replaces the README's), e.g. a sweep
at 11 requested values (the refined grid still finds every fold and Hopf point), shorter
time spans, small maps, one local worker. The commands stay what the README says: the
options, scenes and overrides given there are all kept.

What passes: exit code 0 (``verify`` may also exit 1, its verdict "a state not
confirmed"), and every file the command names (``-o``, ``--plot``, ``--energy-plot``,
``--collect``) exists and is not empty.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from click.testing import CliRunner

from pendres.cli.main import COMMANDS, cli

from conftest import ROOT

README = ROOT / "README.md"
CONFIGS = ROOT / "configs"

#: The scaling rule: options appended to a documented command, per pendres command.
SCALE = {
    "simulate": ["--set", "time.end=100"],
    "modulate": ["--set", "time.end=400"],
    "sweep": ["--num", "11"],
    "map": ["--x-num", "4", "--y-num", "3", "--jobs", "1"],
    "verify": ["--starts", "1", "--jobs", "1", "--t-max", "6000"],
    "batch": ["--jobs", "1"],
}

#: Documented commands that are not run here, with the reason (each must still be in the
#: README: a stale entry fails :func:`test_skipped_commands_are_still_documented`).
NOT_RUN = {
    "dask scheduler --host 0.0.0.0 --port 8786 &":
        "starts a cluster on every interface; tests/test_cluster.py runs the same recipe on 127.0.0.1",
    "dask worker tcp://HEAD:8786 --nthreads 1 --nworkers 4":
        "needs the scheduler above (tests/test_cluster.py)",
    "pendres verify configs/fig4.yaml --scheduler tcp://HEAD:8786":
        "needs the scheduler above (tests/test_cluster.py runs verify on a loopback one)",
    "pendres batch study.yaml --scheduler-file scheduler.json --collect study.h5":
        "needs a SLURM cluster; tests/test_cluster.py runs batch --scheduler-file on a loopback one",
}

#: Shell steps that are not commands of the toolkit: installing it, running this suite.
_NOT_STEPS = ("python3 -m pip install", "python3 -m pytest", "python3 -m venv")
_PLACEHOLDER = re.compile(r"\[|…|\b(SCENE|MANIFEST|COMMAND|HOST|ADDR|OUT|FIG|PARAM)\b")
_OUTPUT_OPTIONS = ("-o", "--output", "--plot", "--energy-plot", "--collect")


@dataclass(frozen=True)
class Documented:
    where: str      # file:line
    text: str       # the command as written

    @property
    def shell(self) -> bool:
        return any(t in self.text for t in ("|", "for ", "$"))


def _steps(line: str) -> list[str]:
    """``a && b`` -> the steps that are commands of the toolkit (``VAR=value`` prefixes, an
    environment for the step, do not change what it is)."""
    def command(step):
        return re.sub(r"^(\w+=\S*\s+)+", "", step.strip())
    return [s.strip() for s in line.split("&&") if s.strip() and not command(s).startswith(_NOT_STEPS)]


def documented_commands() -> list[Documented]:
    out: list[Documented] = []
    lines = README.read_text(encoding="utf-8").splitlines()
    fence = None
    block: list[str] = []
    for no, line in enumerate(lines, 1):
        if line.startswith("```"):
            if fence is None:
                fence, block, start = line[3:].strip(), [], no + 1
            else:
                if fence == "sh":
                    out.extend(_sh_block(block, start))
                fence = None
            continue
        if fence is not None:
            block.append(line)
            continue
        if re.match(r"    (pendres |python3 -c )", line):
            text, k = line.strip(), no
            while text.endswith("\\"):        # a command continued on the next line
                text = text[:-1].rstrip() + " " + lines[k].strip()
                k += 1
            out.append(Documented(f"README.md:{no}", text))
            continue
        for span in re.findall(r"`([^`]+)`", line):
            if (re.match(r"pendres (" + "|".join(COMMANDS) + r") ", span) and "configs/" in span
                    and not _PLACEHOLDER.search(span)):
                out.append(Documented(f"README.md:{no}", span))
    for path in sorted(CONFIGS.glob("*.yaml")):
        for no, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            m = re.match(r"#\s+(pendres .*)$", line)
            if m:
                text = m.group(1).split("  #")[0].strip()
                out.append(Documented(f"configs/{path.name}:{no}", text))
    return out


def _sh_block(block: list[str], start: int) -> list[Documented]:
    out, i = [], 0
    while i < len(block):
        line = block[i]
        if line.startswith("for "):        # a loop with its pipe: one shell command
            j = i
            while not block[j].lstrip().startswith("done"):
                j += 1
            out.append(Documented(f"README.md:{start + i}", "\n".join(block[i:j + 1])))
            i = j + 1
            continue
        text = line.split("  #")[0].strip()
        for step in _steps(text):
            out.append(Documented(f"README.md:{start + i}", step))
        i += 1
    return out


COMMANDS_FOUND = documented_commands()
#: each distinct command once (the README repeats some in its table of figures)
DISTINCT = list({c.text: c for c in reversed(COMMANDS_FOUND)}.values())[::-1]


def scaled(argv: list[str]) -> list[str]:
    """argv (after ``pendres``) with the options of :data:`SCALE` appended."""
    return [*argv, *SCALE.get(argv[0], [])]


def named_outputs(argv: list[str]) -> list[str]:
    return [argv[k + 1] for k, a in enumerate(argv[:-1]) if a in _OUTPUT_OPTIONS]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(CONFIGS, d / "configs")
    return d


def test_the_readme_documents_commands():
    kinds = {c.text.split()[1] for c in COMMANDS_FOUND if c.text.startswith("pendres ")}
    # every command the toolkit has is shown at least once with a scene (resonances: in its
    # synopsis only; warmup takes no scene, tests/test_first_run.py runs it)
    assert set(COMMANDS) - {"resonances", "warmup"} <= kinds, set(COMMANDS) - kinds
    assert any(c.where.startswith("configs/") for c in COMMANDS_FOUND)


def test_skipped_commands_are_still_documented():
    texts = {c.text for c in COMMANDS_FOUND}
    assert set(NOT_RUN) <= texts, set(NOT_RUN) - texts


@pytest.mark.parametrize("doc", [c for c in DISTINCT if not c.shell and c.text not in NOT_RUN
                                 and c.text.startswith("pendres ")], ids=lambda c: c.where)
def test_documented_options_parse(doc):
    """Cheap and fast: every documented command line parses (options exist, values have
    their types) -- click's parsing without the command's body."""
    argv = shlex.split(doc.text)[1:]
    command = cli.get_command(None, argv[0])
    ctx = command.make_context(argv[0], scaled(argv)[1:], resilient_parsing=False)
    ctx.close()


def run(doc: Documented, cwd: Path):
    if doc.shell:
        env = {**os.environ, "PATH": str(Path(sys.executable).parent) + os.pathsep + os.environ["PATH"]}
        text = doc.text
        if "jq" in text and shutil.which("jq") is None:
            pytest.skip("jq is not installed")
        r = subprocess.run(["bash", "-o", "pipefail", "-c", text], cwd=cwd, env=env,
                           capture_output=True, text=True, timeout=120)
        return r.returncode, r.stdout + r.stderr, []
    argv = shlex.split(doc.text)
    if argv[0] == "python3":
        r = subprocess.run([sys.executable, *argv[1:]], cwd=cwd, capture_output=True, text=True,
                           timeout=120)
        return r.returncode, r.stdout + r.stderr, []
    assert argv[0] == "pendres", doc
    args = scaled(argv[1:])
    old = os.getcwd()
    os.chdir(cwd)
    try:
        r = CliRunner().invoke(cli, args)
    finally:
        os.chdir(old)
    return r.exit_code, r.output + (str(r.exception) if r.exception and r.exit_code not in (0, 1, 2, 3)
                                    else ""), named_outputs(args)


@pytest.mark.slow
@pytest.mark.parametrize("doc", [c for c in DISTINCT if c.text not in NOT_RUN],
                         ids=lambda c: c.where)
def test_documented_command_runs(doc, workdir):
    code, output, outputs = run(doc, workdir)
    allowed = (0, 1) if doc.text.startswith("pendres verify") else (0,)
    assert code in allowed, f"{doc.where}: {doc.text}\nexit {code}\n{output[-2000:]}"
    for name in outputs:
        p = workdir / name
        assert p.is_file() and p.stat().st_size > 0, f"{doc.where}: {name} not written"


# --------------------------------------------------------------------------- the options table

def _options_table():
    import importlib.util
    spec = importlib.util.spec_from_file_location("options_table", ROOT / "scripts" / "options_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_options_table_is_the_code():
    ot = _options_table()
    documented = ot.readme_table(README.read_text(encoding="utf-8"))
    assert documented is not None, "README.md lost its options-table markers"
    assert documented == ot.table(), "README options table is stale: python scripts/options_table.py --write"


def test_an_option_has_one_spelling_and_type_everywhere():
    """The same option name means the same flags, type and choices in every command (one
    decorator in cli/common.py)."""
    import click
    seen = {}
    for name, cmd in _options_table().commands().items():
        for p in cmd.params:
            if not isinstance(p, click.Option):
                continue
            key = max(p.opts, key=len)
            shape = (tuple(sorted(p.opts)), p.is_flag, p.type.name, getattr(p.type, "choices", None), p.multiple)
            seen.setdefault(key, {}).setdefault(shape, []).append(name)
    differ = {k: v for k, v in seen.items() if len(v) > 1}
    assert not differ, differ


#: command -> a short run of it (the README: "every command that writes has the option")
_WRITES = {
    "simulate": ["configs/fig2.yaml"], "modulate": ["configs/fig2.yaml"],
    "steady": ["configs/fig3.yaml"], "sweep": ["configs/fig4.yaml", "--num", "5"],
    "map": ["configs/fig6.yaml"], "curves": ["configs/fig6.yaml"],
    "verify": ["configs/fig4.yaml"], "batch": ["configs/batch.yaml"],
}


@pytest.mark.parametrize("name", sorted(_WRITES))
def test_every_writer_refuses_an_output_above_max_output_gb(name, tmp_path):
    opts = {o for p in cli.get_command(None, name).params for o in getattr(p, "opts", ())}
    assert "--max-output-gb" in opts
    old = os.getcwd()
    os.chdir(ROOT)
    try:
        extra = ["--folder", str(tmp_path / "runs")] if name == "batch" else []
        r = CliRunner().invoke(cli, [name, *_WRITES[name], *extra, "--max-output-gb", "1e-12", "-q"])
    finally:
        os.chdir(old)
    assert r.exit_code == 2, r.output
    assert "--max-output-gb = 1e-12 GB" in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_writers_are_exactly_the_commands_with_an_output():
    outputs = {n for n in COMMANDS
               if {"-o", "--collect"} & {o for p in cli.get_command(None, n).params for o in getattr(p, "opts", ())}}
    assert outputs == set(_WRITES)
