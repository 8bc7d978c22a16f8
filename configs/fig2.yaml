# Fig. 2 of the paper: time histories of z and phi from the full equations
# (13)-(14) with the envelopes of the slow flow (44)-(47); section 4, t in (0, 5000).
params:
  w: 0.23          # sec. 4, text below Fig. 2
  sigma1: -0.02    # sec. 4; px = 1 + sigma1 (eq. 35)
  sigma2: 0.02     # sec. 4; p2 = w + sigma2 (eq. 35)
  p1: 1.76         # sec. 4
  py: 7.3          # sec. 4
  f1: 0.001        # sec. 4
  f2: 0.0005       # sec. 4
  c1: 0.002        # sec. 4
  c2: 0.004        # sec. 4
  rx: 0.001        # sec. 4
  ry: 0.001        # sec. 4
initial:
  # Not given in the paper. The pendulum starts at rest in its static equilibrium
  # (z = phi = 0, zdot = phidot = 0), the only start that needs no invented numbers.
  # The z-mode then builds up through the kinematic resonance px ~ 1 with beats of
  # period ~ 2 pi / |sigma1| ~ 300, and phi through the moment f2 at p2 ~ w, as in the
  # paper's Fig. 2. `pendres modulate` maps this state to a1(0) ~ 5e-4, a2(0) ~ 0.032:
  # the free motion that cancels, at t = 0, the non-resonant forced responses to
  # f1 cos(p1 t) and to the support motion ry sin(py t) (see pendres.modulate).
  z: 0.0
  zdot: 0.0
  phi: 0.0
  phidot: 0.0
time:
  start: 0.0
  end: 5000.0      # sec. 4: "calculated in the interval (0, 5000)"
  dt: 0.05
solver:
  rtol: 1.0e-9
  atol: 1.0e-12
coefficients: derived
outputs:
  series: [z, zdot, phi, phidot]
  extrema: [z, phi]
