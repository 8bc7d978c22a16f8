"""The seam between a model and the generic analysis.

* The import rule: nothing outside ``pendres.models`` imports a specific model (read from
  the source files' import statements, module level and inside functions alike).
* The model contract, for every model in ``models.VARIANTS`` (each case at each order): the
  compiled kernel against the
  numpy vector field (two implementations), the Jacobian against central finite
  differences, the steady states against the fixed-point equations and against a
  many-start scipy ``fsolve`` on the vector field (an independent root finder: every root it
  converges to must be among the listed states), ``initial_state`` / ``reconstruct`` as
  inverses, and ``steady``, ``sweep`` and ``modulate`` with every plot option through the
  command line (a figure a model lacks is refused in one line before any work).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import fsolve

from pendres import models
from pendres.cli.main import cli
from pendres.models.base import RESIDUAL_TOL, Model
from pendres.params import Initial, Params

from conftest import ROOT

SRC = ROOT / "src" / "pendres"
MODELS_DIR = SRC / "models"

#: The model folders (each a model) and the names their Model objects have in the registry.
MODEL_FOLDERS = sorted(p.name for p in MODELS_DIR.iterdir() if (p / "__init__.py").is_file())
MODEL_OBJECTS = sorted(n for n, v in vars(models).items() if isinstance(v, Model))


def imported_names(path: Path):
    """(line, dotted name) of every module or name an import statement of ``path`` brings in,
    relative imports resolved against the file's package."""
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    package = parts[:-1]   # a module's package; for an __init__, the package itself
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            for a in node.names:
                yield node.lineno, f"{module}.{a.name}"


def specific_model_imports(path: Path):
    """The imports of ``path`` that name a specific model (a model folder of pendres.models,
    or a Model object of the registry)."""
    out = []
    for line, name in imported_names(path):
        bits = name.split(".")
        if bits[:2] == ["pendres", "models"] and len(bits) > 2 and (
                bits[2] in MODEL_FOLDERS or bits[2] in MODEL_OBJECTS):
            out.append(f"{path.relative_to(SRC)}:{line}: {name}")
    return out


def test_the_rule_reader_sees_model_imports():
    # the reader finds what the registry itself imports (so the rule below can fail)
    found = specific_model_imports(MODELS_DIR / "__init__.py")
    assert len(MODEL_FOLDERS) >= 2 and set(MODEL_FOLDERS) == {"primary", "internal12"}
    assert any(".primary." in f for f in found) and any(".internal12." in f for f in found)


def test_nothing_outside_models_imports_a_specific_model():
    offending = []
    for path in sorted(SRC.rglob("*.py")):
        if MODELS_DIR in path.parents:
            continue
        offending += specific_model_imports(path)
    assert offending == []


# --------------------------------------------------------------------------- the contract

#: One parameter point per model, with both excitations on (so no mirror images: f2 > 0),
#: and the non-resonant excitations f1, ry on for the first-order mapping.
POINTS = {
    "primary": Params(w=0.23, f2=0.001, c1=0.002, c2=0.003, rx=0.002).replace(sigma2=-0.03),
    "internal-1:2": Params(w=0.5, c1=0.02, c2=0.01, rx=1e-3, px=1.01, f2=1e-4, p2=0.505),
}
FORCED = dict(ry=0.0005, py=7.3, f1=0.001, p1=3.1)

#: Scenes and overrides for the command-line checks (short runs).
SCENES = {
    "primary": {"steady": ("fig3.yaml", []), "sweep": ("fig4.yaml", ["sweep.num=41"]),
                "modulate": ("fig2.yaml", ["time.end=50"])},
    "internal-1:2": {"steady": ("internal12_saturation.yaml", []),
                     "sweep": ("internal12_saturation.yaml", ["sweep.num=41"]),
                     "modulate": ("internal12_exchange.yaml", ["time.end=50"])},
}


def test_every_model_is_covered_here():
    assert set(POINTS) == set(models.MODELS) == set(SCENES)


@pytest.fixture(params=sorted(models.VARIANTS), ids=lambda k: f"{k[0]}@{k[1]}")
def model(request):
    return models.VARIANTS[request.param]


def _states(model, rng, n):
    scale = np.array([0.2, 0.2, 0.3, 0.3])
    return rng.uniform(-1, 1, (n, len(model.state_names))) * scale


def test_kernel_matches_rhs(model):
    flow = model.flow(POINTS[model.name], "derived")
    p = model.parameter_vector(flow)
    out = np.empty(len(model.state_names))
    for y in _states(model, np.random.default_rng(3), 8):
        model.kernel(0.0, y, p, out)
        np.testing.assert_allclose(out, model.rhs(y, flow), rtol=1e-13, atol=1e-17)


def test_jacobian_matches_finite_differences(model):
    flow = model.flow(POINTS[model.name], "derived")
    y = _states(model, np.random.default_rng(4), 6)
    n = len(model.state_names)
    J = model.jacobian(y, flow)
    assert J.shape == (6, n, n)
    h = 1e-6   # central differences: error ~ h^2 |f'''| ~ 1e-12 here, rounding ~ eps/h ~ 1e-10
    fd = np.stack([(model.rhs(y + h * e, flow) - model.rhs(y - h * e, flow)) / (2 * h)
                   for e in np.eye(n)], axis=-1)
    np.testing.assert_allclose(J, fd, rtol=1e-7, atol=1e-9)


def _missed_roots(model, params, starts=60, seed=5):
    """Roots of the vector field that a many-start fsolve converges to and that are not among
    the model's listed steady states; also returns the listed states."""
    flow = model.flow(params, "derived")
    st = model.solve(flow)
    y = st.cartesian[: int(st.count)]
    rng = np.random.default_rng(seed)
    lo = max(float(np.max(np.abs(y))), 0.05) if y.size else 0.1
    missed, converged = [], 0
    for y0 in rng.uniform(-1.5 * lo, 1.5 * lo, (starts, len(model.state_names))):
        root, info, ier, _ = fsolve(lambda v: model.rhs(v, flow), y0, xtol=1e-13, full_output=True)
        if ier != 1 or not model.residual(root, flow) <= 1e-9:
            continue
        converged += 1
        if y.size == 0 or np.min(np.max(np.abs(y - root), axis=-1)) > 1e-6 * (1 + np.max(np.abs(root))):
            missed.append(root)
    assert converged >= 5     # the reference saw roots at all
    return missed, st, flow


@pytest.mark.xfail(strict=True, reason="known: at sigma1 = nu = 0 exactly (w = 1/2, px = 1) "
                   "with f2 > 0 the internal-1:2 solver misses the two coupled states")
def test_internal12_is_complete_at_the_exact_centre():
    params = POINTS["internal-1:2"].replace(px=1.0, p2=0.5)
    missed, _, _ = _missed_roots(models.MODELS["internal-1:2"], params)
    assert missed == []


def test_solve_is_complete_and_its_states_solve_the_equations(model):
    missed, st, flow = _missed_roots(model, POINTS[model.name])
    # completeness against an independent root finder: every root fsolve converges to,
    # from many starts, is one of the listed states
    assert missed == []
    n = int(st.count)
    assert n >= 1 and st.a1.shape == st.a2.shape and st.eigenvalues.shape[-1] == len(model.state_names)
    y = st.cartesian[:n]
    assert np.all(st.residual[:n] <= RESIDUAL_TOL)          # the solver's own measure
    # the field at the states against its size at the origin (the forcing), independently
    # of the scaled residual (which is relative per equation, and rounding-level terms of a
    # component that vanishes exactly make it O(1) once the state goes through polar form)
    size = np.max(np.abs(model.rhs(np.zeros_like(y[0]), flow)))
    assert size > 0 and np.max(np.abs(model.rhs(y, flow))) <= 1e-10 * size
    np.testing.assert_allclose(np.hypot(y[:, 0], y[:, 1]), st.a1[:n], rtol=1e-14)


#: The variants whose solver is not certified complete (they take seeds: models.base, "Orders").
INCOMPLETE = sorted(k for k, m in models.VARIANTS.items() if not m.complete)


def test_the_second_orders_are_the_solvers_not_certified_complete():
    assert INCOMPLETE and INCOMPLETE == sorted(k for k in models.VARIANTS if k[1] == 2)


@pytest.mark.parametrize("key", INCOMPLETE, ids=lambda k: f"{k[0]}@{k[1]}")
def test_seeds_add_roots_and_nothing_else(key):
    """``solve(flow, seeds)``: over a flow of shape S = (2,), seeds S + (M, n) -- the listed
    states moved by 1e-6, random points, a NaN row -- keep every listed state and add only
    states that solve the equations (the field against its size at the origin)."""
    model = models.VARIANTS[key]
    params = POINTS[model.name]
    flow = model.flow(params, "derived", px=np.array([params.px, params.px + 0.002]))
    st = model.solve(flow)
    y = st.cartesian                                               # (2, K, 4)
    rng = np.random.default_rng(8)
    seeds = np.concatenate([y + 1e-6 * rng.normal(size=y.shape),
                            rng.uniform(-0.3, 0.3, (2, 6, 4)), np.full((2, 1, 4), np.nan)], axis=1)
    more = model.solve(flow, seeds=seeds)
    assert np.all(np.asarray(more.count) >= np.asarray(st.count))
    for i in range(2):
        n, m = int(st.count[i]), int(more.count[i])
        fl = flow.take(i)
        got = more.cartesian[i, :m]
        for state in y[i, :n]:
            assert np.min(np.max(np.abs(got - state), axis=-1)) <= 1e-12
        size = np.max(np.abs(model.rhs(np.zeros(4), fl)))
        assert np.all(more.residual[i, :m] <= RESIDUAL_TOL)
        assert np.max(np.abs(model.rhs(got, fl))) <= 1e-10 * size


def test_reconstruct_inverts_initial_state(model):
    params = POINTS[model.name].replace(**FORCED)
    model.check(params)
    initial = Initial(z=0.01, zdot=-0.02, phi=0.05, phidot=0.01)
    for t0, forced in ((0.0, True), (12.5, True), (3.0, False)):
        slow = model.initial_state(params, initial, t0, subtract_forced=forced)
        assert slow.shape == (len(model.state_names),)
        back = model.reconstruct(params, slow, t0, add_forced=forced)
        np.testing.assert_allclose(back, initial.as_array(), rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- the commands

PLOTS = {"steady": [("--plot", "steady")], "sweep": [("--plot", None)],
         "modulate": [("--plot", None), ("--energy-plot", "energy")]}


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(PLOTS))
def test_commands_with_every_plot_option(model, command, tmp_path):
    name, overrides = SCENES[model.name][command]
    overrides = overrides + ([f"order={model.order}"] if model.order != 1 else [])
    sets = [a for o in overrides for a in ("--set", o)]
    for option, figure in PLOTS[command]:
        png, out = tmp_path / f"{command}{option}.png", tmp_path / f"{command}{option}.h5"
        args = [command, str(ROOT / "configs" / name), *sets, option, str(png), "-o", str(out)]
        r = CliRunner().invoke(cli, args)
        if figure is None or model.figure(figure) is not None:
            assert r.exit_code == 0, r.output
            assert png.stat().st_size > 0 and out.stat().st_size > 0
        else:
            # refused in one line before any work: no result file, no figure
            assert r.exit_code == 2, r.output
            lines = r.output.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith(f"Error: {option}: ")
            assert model.name in lines[0]
            assert not png.exists() and not out.exists()


# --------------------------------------------------------------------------- the import graph

def _module_of(name: str):
    """The package's source file a dotted name lives in (the longest prefix that is a module)."""
    bits = name.split(".")
    for k in range(len(bits), 1, -1):
        base = SRC.parent.joinpath(*bits[:k])
        if base.with_suffix(".py").is_file():
            return base.with_suffix(".py")
        if (base / "__init__.py").is_file():
            return base / "__init__.py"
    return None


def import_graph():
    """file -> files of the package it imports (module level and inside functions alike)."""
    graph = {}
    for path in sorted(SRC.rglob("*.py")):
        targets = {_module_of(name) for _, name in imported_names(path) if name.startswith("pendres.")}
        graph[path] = {t for t in targets if t is not None and t != path}
    return graph


def _cycle(graph):
    """One cycle of ``graph`` as a list of files, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_a_cycle():
    a, b, c = Path("a"), Path("b"), Path("c")
    assert _cycle({a: {b}, b: {c}, c: {a}}) == [a, b, c, a]
    assert _cycle({a: {b}, b: {c}, c: set()}) is None


def test_the_import_graph_has_no_cycles():
    graph = import_graph()
    assert sum(len(v) for v in graph.values()) > 100     # the graph was read
    cycle = _cycle(graph)
    assert cycle is None, " -> ".join(str(p.relative_to(SRC)) for p in cycle)
