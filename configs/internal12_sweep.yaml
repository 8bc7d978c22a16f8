# Internal resonance 1 = 2w (model internal-1:2): the classic frequency-response curves of
# the autoparametric spring pendulum, the spring's amplitude a1 and the swing's a2 against
# sigma1 = px - 1.  Where the swing is excited (|nu| small, nu = px/2 - w) the spring's
# amplitude is cut down to the saturation value sqrt(4 nu^2 + c2^2) / |kappa|, independent
# of the forcing, and the energy goes into the swing; outside, the swing stays at rest and
# a1 follows the linear resonance curve of the spring.
#   pendres sweep configs/internal12_sweep.yaml --plot internal12_sweep.png
model: internal-1:2
params:
  w: 0.5           # exact internal resonance 1 = 2w
  sigma1: 0.0      # swept
  rx: 0.002        # 7.5 x the threshold at sigma1 = 0
  c1: 0.02         # light damping of the spring mode (not from the paper: the 1:2 case is not analysed there)
  c2: 0.01         # light damping of the swing; sets the saturation value c2/|kappa| at nu = 0
sweep:
  parameter: sigma1
  from: -0.06
  to: 0.06
  num: 2001
