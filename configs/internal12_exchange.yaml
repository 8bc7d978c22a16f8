# Internal resonance 1 = 2w (model internal-1:2): the swing, started slightly off its rest
# position, is excited autoparametrically by the spring mode that the vertical support
# motion drives at px = 1; energy flows from the spring to the swing and back until both
# settle on the saturated state (a1 = c2 / |kappa| = 0.0133, a2 = 0.0565).
# E1, E2 of section 4 against the full equations (tests/test_internal12.py): 0.013, 0.0008.
#   pendres modulate configs/internal12_exchange.yaml --compare --plot exchange.png
model: internal-1:2
params:
  w: 0.5           # exact internal resonance 1 = 2w
  px: 1.0          # sigma1 = 0: vertical support motion at the spring's frequency
  rx: 0.001        # 3.75 x the threshold 2.67e-4 of the swing's instability
  c1: 0.02         # light damping of the spring mode (not from the paper: the 1:2 case is not analysed there)
  c2: 0.01         # light damping of the swing; sets the saturation value c2/|kappa| at nu = 0
initial:
  z: 0.0
  zdot: 0.0
  phi: 0.01        # a small disturbance of the swing (phi = 0 is an exact, unstable solution)
  phidot: 0.0
time:
  start: 0.0
  end: 1500.0
  dt: 0.05
solver:
  rtol: 1.0e-10
  atol: 1.0e-12
outputs:
  series: [z, zdot, phi, phidot]
  extrema: [z, phi]
