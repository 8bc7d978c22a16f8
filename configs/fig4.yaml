# Fig. 4 of the paper: amplitude curves a1, a2 versus sigma1 for sigma2 = -0.03
# (section 6, caption of Fig. 4), drawn from the steady states (48)-(49) of the
# slow flow (44)-(47) with their stability (Routh-Hurwitz / eigenvalues, section 6).
#   pendres sweep configs/fig4.yaml --plot fig4.png
#   pendres map configs/fig4.yaml --plot fig4-map.png
params:
  w: 0.23          # sec. 5, text below eq. (49): "w = 0.23" (parameters of Fig. 3, reused for Figs. 4-5)
  f2: 0.001        # sec. 5: f2 = 0.001
  c1: 0.002        # sec. 5: c1 = 0.002
  c2: 0.003        # sec. 5: c2 = 0.003
  rx: 0.002        # sec. 5: rx = 0.002
  sigma2: -0.03    # caption of Fig. 4: "for sigma2 = -0.03"; p2 = w + sigma2 (eq. 35)
  sigma1: -0.005   # swept; this value (Fig. 5 caption) is the Fig. 3 point, whose states sec. 5 says are marked in Figs. 4-5
  # f1, p1, ry, py do not enter the slow flow (44)-(47); the paper gives none for this figure.
coefficients: derived  # the slow-flow coefficient set (see README: coefficient sets);
                       # --set coefficients=paper gives the printed (44)-(47), with up to 7 states
sweep:
  parameter: sigma1    # horizontal axis of Fig. 4
  from: -0.05          # the whole resonance structure: the peak of a1 near sigma1 = 0 and the
  to: 0.15             # four folds near 0.07-0.12 (derived coefficients; with the paper's
                       # printed ones all four folds lie in -0.03 < sigma1 < 0.001)
  num: 2001
map:                   # where the curves of Figs. 4 and 5 live: number of states over (sigma1, sigma2)
  x: {parameter: sigma1, from: -0.05, to: 0.15, num: 201}
  y: {parameter: sigma2, from: -0.1, to: 0.04, num: 201}
