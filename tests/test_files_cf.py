"""Every kind of file pendres writes describes itself: each variable carries ``units``
(dimensionless quantities say ``1``) and a ``long_name`` (CF conventions), the root
attributes hold the scene's parameters as the scene gave them and never under the name of
one of the file's own variables, and a file with groups opens as an ``xarray.DataTree``.

References: the CF conventions (``units`` on every variable, "1" for dimensionless); the
parameter values as written in the shipped scenes (``configs/*.yaml``).
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from pendres.cli.main import cli
from pendres.io_hdf5 import describe

from conftest import ROOT

xr = pytest.importorskip("xarray")
pytest.importorskip("h5netcdf")

CFG = ROOT / "configs"
PARAMS = ("w", "c1", "c2", "f1", "f2", "p1", "p2", "rx", "px", "ry", "py", "sigma1", "sigma2")

#: file kind -> command line (after ``pendres``); the output is appended as ``-o``
FAST = {
    "simulate": ["simulate", CFG / "fig2.yaml", "--set", "time.end=20"],
    "modulate": ["modulate", CFG / "fig2.yaml", "--set", "time.end=200"],
    "steady": ["steady", CFG / "fig3.yaml", "--all-roots"],
    "sweep-cycles": ["sweep", CFG / "fig5.yaml", "--from", "0.0", "--to", "0.008", "--num", "5", "--cycles"],
    "family": ["sweep", CFG / "fig6.yaml", "--num", "6"],
    "map": ["map", CFG / "fig6.yaml", "--x-num", "4", "--y-num", "3"],
    "map-curves": ["map", CFG / "fig6.yaml", "--x-num", "4", "--y-num", "3", "--curves"],
    "curves": ["curves", CFG / "fig6.yaml"],
    "internal12-sweep": ["sweep", CFG / "internal12_saturation.yaml", "--num", "11"],   # branch points
}
SLOW = {
    "compare": ["modulate", CFG / "fig2.yaml", "--set", "time.end=200", "--compare"],
    "verify": ["verify", CFG / "fig4.yaml", "--set", "params.sigma1=-0.03", "--starts", "1",
               "--jobs", "1", "--t-max", "400"],
    "sweep-verify": ["sweep", CFG / "fig4.yaml", "--num", "5", "--no-cycles", "--verify",
                     "--verify-num", "1", "--jobs", "1"],
    "ode-sweep": ["sweep", "sigma2", CFG / "fig5.yaml", "--set", "params.rx=0", "--set", "params.f2=0.0003",
                  "--from", "-0.006", "--to", "-0.003", "--num", "5", "--no-cycles", "--ode-sweep",
                  "--rate", "1e-4"],
    "validity-map": ["map", "sigma2", "f2", CFG / "fig5.yaml", "--set", "params.rx=0.0005",
                     "--x-from", "-0.012", "--x-to", "0.004", "--x-num", "2", "--y-from", "0.0002",
                     "--y-to", "0.0006", "--y-num", "2", "--verify", "--jobs", "1"],
}


def write(tmp_path, kind, args):
    out = tmp_path / f"{kind}.h5"
    r = CliRunner().invoke(cli, [str(a) for a in args] + ["-o", str(out), "-q"])
    assert r.exit_code in (0, 1), r.output
    return out


def check_file(path, scene_params: dict | None = None):
    """Every variable has units and long_name; root attributes name no variable; groups open
    as a DataTree (plain files as a Dataset)."""
    with h5py.File(path, "r") as f:
        variables = []
        f.visititems(lambda n, o: variables.append((n, o)) if isinstance(o, h5py.Dataset) else None)
        assert variables
        for name, ds in variables:
            for key in ("units", "long_name"):
                value = ds.attrs.get(key)
                assert value is not None and str(value if not isinstance(value, bytes) else value.decode()), \
                    f"{path.name}: {name} has no {key}"
        root_vars = {n for n, _ in variables if "/" not in n}
        clash = root_vars & set(f.attrs)
        assert not clash, f"{path.name}: attributes named like variables: {clash}"
        if scene_params:
            assert set(scene_params) & set(f.attrs), f"{path.name}: no parameter attributes"
            for k, v in scene_params.items():
                if k in f.attrs:
                    assert f.attrs[k] == v, (k, f.attrs[k], v)   # as the scene wrote it, not px - 1
        groups = []
        f.visititems(lambda n, o: groups.append(n) if isinstance(o, h5py.Group) else None)
    if groups:
        tree = xr.open_datatree(path, engine="h5netcdf")
        assert set(groups) <= {p.lstrip("/") for p in tree.groups}
        tree.close()
    ds = xr.open_dataset(path, engine="h5netcdf")
    for name in ds.variables:
        assert "units" in ds[name].attrs, name
    ds.close()


def test_the_table_knows_prefixed_names():
    assert describe("a2") == {"units": "rad", "long_name": "amplitude a2 of the swing angle phi"}
    assert describe("start_measured_a1_max")["units"] == "1"
    assert describe("fold_sigma1")["long_name"].startswith("at the fold:")
    assert describe("no_such_quantity") == {}


#: sigma1 as each shipped scene writes it (px = 1 + sigma1 in the record; px - 1 would give
#: e.g. -0.0050000000000000044 for fig3 and fig5)
SIGMA1 = {"fig2": -0.02, "fig3": -0.005, "fig4": -0.005, "fig5": -0.005, "fig6": -0.01,
          "internal12_saturation": 0.0}


@pytest.mark.parametrize("kind", sorted(FAST))
def test_every_variable_is_described(kind, tmp_path):
    check_file(write(tmp_path, kind, FAST[kind]), {"sigma1": SIGMA1[FAST[kind][1].stem]})


@pytest.mark.slow
@pytest.mark.parametrize("kind", sorted(SLOW))
def test_every_variable_is_described_full_ode(kind, tmp_path):
    check_file(write(tmp_path, kind, SLOW[kind]))


def test_batch_collection_carries_the_scene(tmp_path):
    m = tmp_path / "m.yaml"
    m.write_text(f"scene: {CFG / 'fig6.yaml'}\ncommand: steady\nset: [params.sigma1=-0.005]\n"
                 "grid: {params.c2: [0.002, 0.02]}\noutput: 'c2={params.c2}.h5'\n"
                 f"folder: {tmp_path / 'runs'}\n")
    out = tmp_path / "study.h5"
    r = CliRunner().invoke(cli, ["batch", str(m), "--jobs", "1", "-q", "--collect", str(out)])
    assert r.exit_code == 0, r.output
    check_file(out, {"sigma1": -0.005, "w": 0.23, "f2": 0.004})
    with h5py.File(out, "r") as f:
        assert f.attrs["coefficients"] == "derived"
        assert "c2" not in f.attrs                  # the grid's coordinate, not an attribute
        np.testing.assert_array_equal(f["c2"][()], [0.002, 0.02])
    for p in (tmp_path / "runs").glob("*.h5"):
        check_file(p)
