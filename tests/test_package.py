"""The package's promises: exports, version, README and CI agree with the code."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pendres
from pendres.config import SCHEMA

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_every_export_resolves_and_functions_are_not_shadowed_by_modules():
    import pendres.cli.modulate  # noqa: F401  (imports the stage modules, as the CLI does)
    import pendres.cli.simulate  # noqa: F401
    import pendres.cli.sweep  # noqa: F401
    for name in pendres.__all__:
        assert getattr(pendres, name) is not None
    for name in ("simulate", "modulate", "sweep", "solve_steady", "compare"):
        assert callable(getattr(pendres, name)) and not isinstance(getattr(pendres, name), type(sys))


def test_version_is_one_fact():
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert meta["project"]["version"] == pendres.__version__
    out = subprocess.run([sys.executable, "-m", "pendres.cli.main", "--version"],
                         capture_output=True, text=True, check=True).stdout
    assert pendres.__version__ in out


def _quick_start_commands():
    block = README.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```sh\n(.*?)\n```", block, re.S)


def test_ci_runs_exactly_the_readme_test_command():
    install_and_run, test = _quick_start_commands()
    assert "pendres simulate configs/fig2.yaml" in install_and_run
    ci = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert test.strip() in ci
    # every other test run of CI is documented too (README, Development)
    runs = [line for line in ci if "pytest" in line and not line.startswith("#")]
    assert len(runs) == 2 and all(line in README for line in runs)
    assert any(line.startswith("NPY_DISABLE_CPU_FEATURES=X86_V4 ") for line in runs)


def test_readme_documents_every_scene_key():
    def keys(schema, prefix=""):
        for k, v in schema.items():
            yield prefix + k
            if isinstance(v, dict):
                yield from keys(v, prefix + k + ".")
    for dotted in keys(SCHEMA):
        leaf = dotted.rsplit(".", 1)[-1]
        assert f"`{leaf}`" in README or f"`{dotted}`" in README, dotted


def test_readme_library_example_runs(monkeypatch, tmp_path):
    block = README.split("## Library", 1)[1]
    code = re.search(r"```python\n(.*?)\n```", block, re.S).group(1)
    # run where its relative names work -- configs/ -- but write (fig3-sweep.h5) into tmp_path
    (tmp_path / "configs").symlink_to(ROOT / "configs")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    assert 0 < namespace["err"].E1 < 0.1 and int(namespace["states"].count) >= 1
    assert namespace["many"].count.shape == namespace["sigma1"].shape
    assert (tmp_path / "fig3-sweep.h5").is_file()
