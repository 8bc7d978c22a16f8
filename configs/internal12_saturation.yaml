# Internal resonance 1 = 2w (model internal-1:2): saturation.  a1 and a2 against the
# support amplitude rx at fixed detunings: below the threshold (rx = 2.7e-4 here) the swing
# is at rest and a1 grows linearly with rx; above it a1 stays at the saturation value
# c2 / |kappa| = 0.0133 while the swing takes every further increase (a2 ~ sqrt(rx)).
# Checked against the full equations in tests/test_internal12.py (a1 constant to 0.3 %).
#   pendres sweep configs/internal12_saturation.yaml --plot internal12_saturation.png
model: internal-1:2
params:
  w: 0.5           # exact internal resonance 1 = 2w
  px: 1.0          # sigma1 = 0: vertical support motion at the spring's frequency
  rx: 0.001        # swept
  c1: 0.02         # light damping of the spring mode (not from the paper: the 1:2 case is not analysed there)
  c2: 0.01         # light damping of the swing; sets the saturation value c2/|kappa| at nu = 0
sweep:
  parameter: rx
  from: 0.0
  to: 0.002
  num: 401
