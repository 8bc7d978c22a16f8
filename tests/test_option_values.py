"""A bad value of a typed option is the one line of every other bad input.

``KEY: got VALUE, expected ...`` (README, shell contract: exit code 2, one line, no usage
text), for the options whose values click converts (numbers, ranges, choices) as for
those pendres parses itself (``--jobs``, ``--starts``, ``--set``).
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from pendres.cli.main import cli

from conftest import ROOT

FIG3 = str(ROOT / "configs" / "fig3.yaml")
FIG6 = str(ROOT / "configs" / "fig6.yaml")


@pytest.mark.parametrize("args, line", [
    (["sweep", FIG3, "--num", "abc"], "Error: --num: got 'abc', expected a whole number"),
    (["sweep", FIG3, "--from", "x"], "Error: --from: got 'x', expected a number"),
    (["map", FIG6, "--x-num", "2.5"], "Error: --x-num: got '2.5', expected a whole number"),
    (["curves", FIG6, "--y-to", "high"], "Error: --y-to: got 'high', expected a number"),
    (["steady", FIG3, "--format", "xml"], "Error: --format: got 'xml', expected one of text, json"),
    (["warmup", "--format", "yaml"], "Error: --format: got 'yaml', expected one of text, json"),
    (["steady", FIG3, "--max-output-gb", "0"], "Error: --max-output-gb: got '0', expected a number > 0"),
    (["verify", FIG3, "--wait-workers", "1e6"],
     "Error: --wait-workers: got '1e6', expected a number in (0, 86400]"),
    # pendres's own parsing, for comparison: the same shape
    (["verify", FIG3, "--jobs", "x"], "Error: --jobs: got 'x', expected a whole number >= 1"),
])
def test_a_bad_option_value_is_one_line_naming_option_value_and_expectation(args, line):
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    assert r.output == line + "\n"


def test_good_typed_values_still_convert(tmp_path):
    r = CliRunner().invoke(cli, ["sweep", "sigma1", FIG3, "--from", "-0.01", "--to", "0", "--num", "3",
                                 "--format", "json", "--max-output-gb", "0.5", "-q"])
    assert r.exit_code == 0, r.output
    import json
    doc = json.loads(r.output)
    assert [p["value"] for p in doc["points"]] == [-0.01, -0.005, 0.0]


@pytest.mark.parametrize("extra, line", [
    (["--verify-num", "3"],
     "Error: --verify-num: got '3', expected --verify with it (--verify-num applies only to --verify)"),
    (["--verify-num", "21"],    # the default value, given: still a sign of a missing --verify
     "Error: --verify-num: got '21', expected --verify with it (--verify-num applies only to --verify)"),
    (["--rate", "1e-6"],
     "Error: --rate: got '1e-6', expected --ode-sweep with it (--rate applies only to --ode-sweep)"),
    (["--verify", "--jump-tol", "1e-3"],
     "Error: --jump-tol: got '1e-3', expected --ode-sweep with it (--jump-tol applies only to --ode-sweep)"),
])
def test_an_option_of_a_check_not_asked_for_is_refused_not_ignored(extra, line):
    """`sweep --verify-num 3` without --verify used to run the plain sweep without a word."""
    r = CliRunner().invoke(cli, ["sweep", "sigma1", FIG3, "--num", "3", *extra])
    assert r.exit_code == 2, r.output
    assert r.output == line + "\n"
