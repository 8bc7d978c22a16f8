"""The closed vocabularies: special points, settled motions, verdicts; one table each for
producers and writers.

Every special point pendres reports, with its label in AUTO's vocabulary (AUTO-07P: LP limit
point, BP branch point, HB Hopf bifurcation, PD period doubling, TR torus; the
codimension-2 points CP cusp, BT Bogdanov-Takens, ZH zero-Hopf, HH double Hopf, GH
generalised Hopf). The subsets below are what each producer emits, in the order of the
integer codes the HDF5 files use (``flag_values`` / ``flag_meanings``): append, never
reorder. The same holds for the classes of settled motion (``attractor``), the verdicts of
the judge (``verify``) and the quantities they measure. A leaf module: folds, curves, cycles,
attractor, verify, batch and io_hdf5 import from here.
"""

from __future__ import annotations

#: kind -> AUTO label of every special point (a homoclinic approach has no AUTO label
#: outside HomCont: "HC" here).
LABELS = {
    "fold": "LP", "branch-point": "BP", "hopf": "HB",
    "period-doubling": "PD", "torus": "TR", "homoclinic": "HC",
    "cusp": "CP", "bogdanov-takens": "BT", "zero-hopf": "ZH", "hopf-hopf": "HH",
    "generalised-hopf": "GH",
}

#: Stability changes of steady states along one parameter (``folds``, sweeps).
CHANGE_KINDS = ("fold", "hopf", "branch-point")

#: Special points on a branch of periodic orbits (``cycles.branch``).
CYCLE_KINDS = ("hopf", "fold", "period-doubling", "torus", "homoclinic")

#: Stability changes along a branch of exact tori (``torus.branch``): a real exponent through
#: zero where the branch folds, a complex pair (Neimark-Sacker), an exponent at half a lattice
#: frequency, a real exponent through zero where the branch does not fold (a branch point:
#: the symmetry-breaking bifurcations of the symmetric tori).
TORUS_KINDS = ("fold", "torus", "period-doubling", "branch-point")

#: Curves in two parameters and their codimension-2 points (``curves``).
CURVE_KINDS = ("fold", "hopf")
POINT_KINDS = ("cusp", "bogdanov-takens", "zero-hopf", "hopf-hopf", "generalised-hopf")

#: The criticality of a Hopf point from its first Lyapunov coefficient (``folds.HopfPoint``).
HOPF_KINDS = ("supercritical", "subcritical", "degenerate", "unknown")

#: Classes of settled motion of the full equations, in the order used in output files
#: (``attractor.measure``).
CLASSES = ("steady", "modulated", "escaped", "unsettled")

#: Measured quantities of an attractor (NaN where they do not apply); each has an
#: estimated uncertainty ``<name>_unc`` in the same units (``attractor.Attractor``).
QUANTITIES = ("a1", "a2", "theta1", "theta2", "a1_min", "a1_max", "a2_min", "a2_max", "period",
              "z_min", "z_max", "phi_min", "phi_max")

#: Verdicts of a prediction, in the order used in output files (codes are indices;
#: ``verify.MEANINGS`` says each in one line).
VERDICTS = ("confirmed", "moved", "undecided", "steady", "modulated", "escaped", "unsettled")

#: The quantities of a cycle prediction compared with a modulated measurement (``verify``).
CYCLE_KEYS = ("period", "a1_min", "a1_max", "a2_min", "a2_max")

#: The quantities of an exact state (a torus) compared with a steady measurement (``verify``).
EXACT_KEYS = ("a1", "a2", "z_min", "z_max", "phi_min", "phi_max")

#: How one run of a batch went (``batch``: its records, the collection's ``failed``).
DONE, SKIPPED, FAILED = "done", "skipped", "failed"

assert set(CHANGE_KINDS + CYCLE_KINDS + TORUS_KINDS + CURVE_KINDS + POINT_KINDS) <= set(LABELS)
assert set(VERDICTS) >= set(CLASSES) and set(CYCLE_KEYS) <= set(QUANTITIES)
assert set(EXACT_KEYS) <= set(QUANTITIES)
