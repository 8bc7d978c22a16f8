"""Scene validation: every bad-input class gets one line naming key, value and expectation."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pendres.config import SCHEMA, load_scene, parse_scene
from pendres.errors import SceneError
from pendres.params import Params

ROOT = Path(__file__).resolve().parent.parent
# every shipped scene; configs/batch.yaml is a batch manifest (tests/test_batch.py), not a scene
CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yaml") if p.name != "batch.yaml")

BASE = "params: {w: 0.23}\ntime: {end: 10}\n"


def error_of(text, overrides=()):
    with pytest.raises(SceneError) as info:
        parse_scene(text, overrides)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_shipped_scenes_are_valid(path):
    scene = load_scene(path)
    assert scene.params.w > 0
    assert scene.source == path.read_text()


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_shipped_scene_values_say_where_they_come_from(path):
    # every params line carries a comment naming its source in the paper
    lines = [ln for ln in path.read_text().splitlines()
             if ln.startswith("  ") and ":" in ln and not ln.strip().startswith("#")]
    data = yaml.safe_load(path.read_text())
    for key in data.get("params", {}):
        line = next(ln for ln in lines if ln.strip().startswith(f"{key}:"))
        assert "#" in line, f"{path.name}: params.{key} has no comment"


def test_detunings_define_px_and_p2():
    s = parse_scene("params: {w: 0.23, sigma1: -0.02, sigma2: 0.02}")
    assert s.params.px == pytest.approx(0.98)
    assert s.params.p2 == pytest.approx(0.25)
    assert s.params.sigma1 == pytest.approx(-0.02)
    assert s.params.sigma2 == pytest.approx(0.02)


def test_defaults():
    s = parse_scene(BASE)
    p = s.params
    assert (p.c1, p.c2, p.f1, p.f2, p.rx, p.ry) == (0, 0, 0, 0, 0, 0)
    assert p.px == 1.0 and p.p2 == p.w  # exact resonance unless detuned
    assert s.initial.as_array().tolist() == [0, 0, 0, 0]
    assert s.coefficients == "derived"
    assert s.time.start == 0 and s.time.n_samples == 101


@pytest.mark.parametrize("text, key, expected", [
    ("params: {w: -1}", "params.w", "w > 0"),
    ("params: {w: 0}", "params.w", "w > 0"),
    ("params: {w: 0.2, c1: -0.1}", "params.c1", ">= 0"),
    ("params: {w: 0.2, c2: -1e-3}", "params.c2", ">= 0"),
    ("params: {w: .nan}", "params.w", "finite"),
    ("params: {w: .inf}", "params.w", "finite"),
    ("params: {w: '0.2'}", "params.w", "a number"),
    ("params: {w: true}", "params.w", "a number"),
    ("params: {w: 0.2, px: 1, sigma1: 0}", "params.sigma1", "not both"),
    ("params: {w: 0.2, p2: 1, sigma2: 0}", "params.sigma2", "not both"),
    ("params: {c1: 0.1}", "params.w", "required"),
    ("time: {end: 1}", "params", "mapping"),
    ("params: {w: 0.2}\ntime: {end: 0}", "time.end", "end > start"),
    ("params: {w: 0.2}\ntime: {start: 5, end: 2}", "time.end", "end > start"),
    ("params: {w: 0.2}\ntime: {end: 2, samples: 1}", "time.samples", ">= 2"),
    ("params: {w: 0.2}\ntime: {end: 2, samples: 2.5}", "time.samples", "an integer"),
    ("params: {w: 0.2}\ntime: {end: 2, dt: -1}", "time.dt", "dt > 0"),
    ("params: {w: 0.2}\ntime: {end: 2, dt: 0.1, samples: 3}", "time.dt", "only one"),
    ("params: {w: 0.2}\nsolver: {rtol: 0.5}", "solver.rtol", "tolerance"),
    ("params: {w: 0.2}\nsolver: {rtol: 1e-20}", "solver.rtol", "tolerance"),
    ("params: {w: 0.2}\nsolver: {atol: 0}", "solver.atol", "tolerance"),
    ("params: {w: 0.2}\nsolver: {max_steps: 0}", "solver.max_steps", ">= 1"),
    ("params: {w: 0.2}\nsolver: {method: rk4}", "solver.method", "dop853"),
    ("params: {w: 0.2}\ncoefficients: mine", "coefficients", "derived"),
    ("params: {w: 0.2}\noutputs: {series: [z, q]}", "outputs.series", "phidot"),
    ("params: {w: 0.2}\noutputs: {series: z}", "outputs.series", "a list"),
    ("params: {w: 0.2}\ninitial: {z: -1.5}", "initial.z", "z > -1"),
    ("params: {w: 0.2}\nsweep: {parameter: q, from: 0, to: 1, num: 3}", "sweep.parameter", "sigma1"),
    ("params: {w: 0.2}\nsweep: {parameter: c2, from: 0, to: 1}", "sweep.num", "required"),
    ("params: {w: 0.2}\nsweep: {parameter: c2, from: 1, to: 1, num: 3}", "sweep.to", "different"),
    ("params: {w: 0.2}\nsweep: {family: {c2: []}}", "sweep.family.c2", "non-empty"),
    ("params: 3", "params", "a mapping"),
    ("- 1\n- 2", "scene", "YAML mapping"),
])
def test_bad_values_name_key_value_and_expectation(text, key, expected):
    msg = error_of(text)
    assert msg.startswith(key + ":"), msg
    assert expected in msg, msg


@pytest.mark.parametrize("text, key, suggestion", [
    ("params: {w: 0.2, sigm1: 0.1}", "params.sigm1", "sigma1"),
    ("parms: {w: 0.2}", "parms", "params"),
    ("params: {w: 0.2}\nsolver: {rtl: 1e-6}", "solver.rtl", "rtol"),
    ("params: {w: 0.2}\ntime: {ned: 1}", "time.ned", "end"),
    ("params: {w: 0.2}\nmap: {x: {parameter: c1, from: 0, to: 1, num: 2, nmu: 3}}", "map.x.nmu", "num"),
])
def test_unknown_keys_at_any_level_suggest_the_right_one(text, key, suggestion):
    msg = error_of(text)
    assert msg.startswith(key + ": got an unknown key"), msg
    assert f"did you mean '{suggestion}'" in msg


def test_broken_yaml_names_line():
    msg = error_of("params: {w: 0.2\ntime: [")
    assert "broken YAML" in msg and "line" in msg
    # the placeholder reads as words, as "got an unknown key" does, not as a quoted value
    assert ": got broken YAML, expected valid YAML: " in msg and "'(broken YAML)'" not in msg


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(SceneError, match="existing scene file"):
        load_scene(tmp_path / "nope.yaml")
    with pytest.raises(SceneError, match="not a directory"):
        load_scene(tmp_path)
    bad = tmp_path / "bin.yaml"
    bad.write_bytes(b"\xff\xfe\x00params")
    with pytest.raises(SceneError, match="readable UTF-8"):
        load_scene(bad)


def test_overrides_set_and_validate():
    s = parse_scene(BASE, ["params.c2=0.004", "params.sigma1=-0.01", "time.end=20",
                           "coefficients=paper", "outputs.series=[z]"])
    assert s.params.c2 == 0.004 and s.params.px == pytest.approx(0.99)
    assert s.time.end == 20 and s.coefficients == "paper" and s.outputs.series == ("z",)
    assert error_of(BASE, ["params.c2=-1"]).startswith("params.c2:")
    assert "did you mean 'c2'" in error_of(BASE, ["params.cc2=1"])
    assert error_of(BASE, ["params.c2"]).startswith("--set:")
    assert error_of(BASE, ["params=1"]).startswith("--set params:")
    assert error_of(BASE, ["params.w=abc"]).startswith("params.w: got 'abc'")


def test_override_does_not_touch_source_text():
    s = parse_scene(BASE, ["params.c2=0.004"])
    assert s.source == BASE


def test_schema_params_match_record():
    # every Params field is a scene key, plus the two detunings
    fields = set(Params.__dataclass_fields__)
    assert set(SCHEMA["params"]) == fields | {"sigma1", "sigma2"}


def test_params_replace_keeps_detuning_when_w_changes():
    p = Params(w=0.23, p2=0.25)
    q = p.replace(w=0.3)
    assert q.sigma2 == pytest.approx(p.sigma2)
    assert p.replace(sigma1=0.01).px == pytest.approx(1.01)
    assert math.isclose(p.replace(sigma2=-0.01).p2, 0.22)


def test_help_imports_no_heavy_module():
    code = ("import sys; from click.testing import CliRunner; from pendres.cli.main import cli;"
            "r = CliRunner().invoke(cli, ['--help']); assert r.exit_code == 0, r.output;"
            "heavy = [m for m in ('numpy', 'numba', 'h5py', 'matplotlib', 'scipy') if m in sys.modules];"
            "print(','.join(heavy)); print(r.output)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    heavy, _, helptext = out.partition("\n")
    assert heavy == ""
    for name in ("simulate", "modulate", "steady", "sweep", "map"):
        assert f"  {name} " in helptext


@pytest.mark.parametrize("text, overrides", [
    ("params: {w: 0.23}\ntime: {dt: 0.1}\n", ()),
    ("params: {w: 0.23}\ntime: {}\n", ()),
    ("params: {w: 0.23}\ntime: {end: 10}\n", ("time.end=null",)),   # --set time.end=null
])
def test_a_time_section_without_its_end_names_the_key(text, overrides):
    """TimeGrid's one required field: a line naming time.end, not a TypeError's traceback."""
    msg = error_of(text, overrides)
    assert msg == "time.end: got nothing (the key is missing), expected a final time > time.start (the key is required)"
