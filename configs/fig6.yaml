# Fig. 6 of the paper: how the number of steady states changes with the damping c2
# (section 5, text above Fig. 6: "Reducing damping can increase the number of possible
# steady-state amplitudes"). The paper draws the curves (48)-(49) in the (a1, a2) plane
# for several c2; this scene shows the same statement three ways:
#   pendres steady configs/fig6.yaml --all-roots --plot fig6-c2.png --set params.c2=0.002  # one panel
#   pendres sweep configs/fig6.yaml --plot fig6.png     # a1, a2 vs sigma2, one curve per c2 (family)
#   pendres sweep c2 configs/fig6.yaml --from 0.0005 --to 0.03 --num 2951   # the states vs c2 itself
#   pendres map configs/fig6.yaml --plot fig6-map.png   # number of states over (sigma2, c2)
# At sigma2 = -0.04 there are 3 states for c2 below a fold at c2 ~ 0.015 and 1 above it
# (derived coefficients; with --set coefficients=paper: 7, 5, 3, 1 states, folds at
# c2 ~ 0.0100, 0.0165, 0.0193).
params:
  w: 0.23          # sec. 5, text above Fig. 6: w = 0.23
  sigma1: -0.01    # sec. 5, text above Fig. 6: sigma1 = -0.01; px = 1 + sigma1 (eq. 35)
  sigma2: -0.04    # sec. 5, text above Fig. 6: sigma2 = -0.04; p2 = w + sigma2 (eq. 35)
  f2: 0.004        # sec. 5, text above Fig. 6: f2 = 0.004
  c1: 0.004        # sec. 5, text above Fig. 6: c1 = 0.004
  rx: 0.004        # sec. 5, text above Fig. 6: rx = 0.004
  c2: 0.002        # varied in Fig. 6, values not printed; a small one, with the most states
  # f1, p1, ry, py do not enter the slow flow (44)-(47); the paper gives none for this figure.
coefficients: derived  # the slow-flow coefficient set (see README: coefficient sets);
                       # --set coefficients=paper gives the printed (44)-(47), with up to 7 states
sweep:
  parameter: sigma2    # frequency response around the paper's sigma2 = -0.04
  from: -0.1
  to: 0.0
  num: 2001
  family:              # not printed in the paper: two values below and two above the fold at
    c2: [0.002, 0.008, 0.016, 0.025]   # c2 ~ 0.015, so sigma2 = -0.04 has 3, 3, 1, 1 states
map:
  x: {parameter: sigma2, from: -0.1, to: 0.0, num: 201}
  y: {parameter: c2, from: 0.0005, to: 0.03, num: 119}
