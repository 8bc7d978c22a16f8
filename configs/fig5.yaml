# Fig. 5 of the paper: amplitude curves a1, a2 versus sigma2 for sigma1 = -0.005
# (section 6, caption of Fig. 5), from the steady states (48)-(49) of the slow flow
# (44)-(47) with their stability (section 6).
#   pendres sweep configs/fig5.yaml --plot fig5.png
params:
  w: 0.23          # sec. 5, text below eq. (49) (parameters of Fig. 3, "the same values ... as above" for Figs. 4, 5)
  f2: 0.001        # sec. 5: f2 = 0.001
  c1: 0.002        # sec. 5: c1 = 0.002
  c2: 0.003        # sec. 5: c2 = 0.003
  rx: 0.002        # sec. 5: rx = 0.002
  sigma1: -0.005   # caption of Fig. 5: "for sigma1 = -0.005"; px = 1 + sigma1 (eq. 35)
  sigma2: 0.0      # the swept parameter; p2 = w + sigma2 (eq. 35); value used by other commands
  # f1, p1, ry, py do not enter the slow flow (44)-(47); the paper gives none for this figure.
coefficients: derived  # the slow-flow coefficient set (see README: coefficient sets);
                       # --set coefficients=paper gives the printed (44)-(47), with up to 7 states
sweep:
  parameter: sigma2    # horizontal axis of Fig. 5
  from: -0.08          # all six folds lie in -0.054 < sigma2 < -0.010 (paper coefficients)
  to: 0.02
  num: 2001
map:
  x: {parameter: sigma1, from: -0.05, to: 0.05, num: 201}
  y: {parameter: sigma2, from: -0.08, to: 0.02, num: 201}
