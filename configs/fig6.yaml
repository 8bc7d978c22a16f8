# Fig. 6 of the paper: how the number of steady states changes with the damping c2
# (section 5, text above Fig. 6: "Reducing damping can increase the number of possible
# steady-state amplitudes"). The paper draws the curves (48)-(49) in the (a1, a2) plane
# for several c2; this scene reproduces the statement three ways:
#   pendres steady configs/fig6.yaml --plot fig6-c2.png --set params.c2=0.005   # one panel of Fig. 6
#   pendres sweep configs/fig6.yaml --plot fig6.png        # a2, a1 vs sigma2, one curve per c2 (family)
#   pendres sweep c2 configs/fig6.yaml --from 0.0005 --to 0.025 --num 2451      # states vs c2 itself
#   pendres map configs/fig6.yaml --plot fig6-map.png      # number of states over (sigma2, c2)
# At sigma2 = -0.04 (paper coefficients) there are 7 states for c2 < 0.00999, 5 up to 0.0165,
# 3 up to 0.0193 and 1 above (folds in c2).
params:
  w: 0.23          # sec. 5, text above Fig. 6: w = 0.23
  sigma1: -0.01    # sec. 5, text above Fig. 6: sigma1 = -0.01; px = 1 + sigma1 (eq. 35)
  sigma2: -0.04    # sec. 5, text above Fig. 6: sigma2 = -0.04; p2 = w + sigma2 (eq. 35)
  f2: 0.004        # sec. 5, text above Fig. 6: f2 = 0.004
  c1: 0.004        # sec. 5, text above Fig. 6: c1 = 0.004
  rx: 0.004        # sec. 5, text above Fig. 6: rx = 0.004
  c2: 0.005        # varied in Fig. 6; not given in the paper. 0.005 has the most (7) states
  # f1, p1, ry, py do not enter the slow flow (44)-(47); the paper gives none for this figure.
coefficients: derived  # the slow-flow coefficient set (see README: coefficient sets);
                       # --set coefficients=paper gives the printed (44)-(47), with up to 7 states
sweep:
  parameter: sigma2    # frequency response around the paper's sigma2 = -0.04
  from: -0.1
  to: 0.0
  num: 2001
  family:              # chosen so that sigma2 = -0.04 has 7, 5, 3 and 1 states in turn
    c2: [0.005, 0.013, 0.018, 0.025]
map:
  x: {parameter: sigma2, from: -0.1, to: 0.0, num: 201}
  y: {parameter: c2, from: 0.0005, to: 0.03, num: 119}
