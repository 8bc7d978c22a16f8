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
  sigma2: -0.03    # swept; this value (Fig. 4 caption) is the Fig. 3 point, whose states sec. 5 says are marked in Figs. 4-5
  # f1, p1, ry, py do not enter the slow flow (44)-(47); the paper gives none for this figure.
coefficients: derived  # the slow-flow coefficient set (see README: coefficient sets);
                       # --set coefficients=paper gives the printed (44)-(47), with up to 7 states
sweep:
  parameter: sigma2    # horizontal axis of Fig. 5
  from: -0.1           # both folds (near -0.073 and -0.007) and both Hopf points (near 0.003 and
  to: 0.04             # 0.014) of the derived coefficients; the paper's printed ones have six
                       # folds in -0.055 < sigma2 < -0.01
  num: 2001
map:
  x: {parameter: sigma1, from: -0.05, to: 0.15, num: 201}
  y: {parameter: sigma2, from: -0.1, to: 0.04, num: 201}
