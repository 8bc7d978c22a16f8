# Fig. 3 of the paper: all steady-state amplitudes as intersections of the
# curves (48) (dashed) and (49) (solid) in the (a1, a2) plane; stability by
# the Routh-Hurwitz test of section 6 (filled = stable, open = unstable).
#   pendres steady configs/fig3.yaml --all-roots --plot fig3.png
params:
  w: 0.23          # sec. 5, text above Fig. 3: "w = 0.23"
  f2: 0.001        # sec. 5, text above Fig. 3: "f2 = 0.001"
  c1: 0.002        # sec. 5, text above Fig. 3: "c1 = 0.002"
  c2: 0.003        # sec. 5, text above Fig. 3: "c2 = 0.003"
  rx: 0.002        # sec. 5, text above Fig. 3: "rx = 0.002"
  sigma1: -0.005   # not printed for Fig. 3; sec. 5 says its amplitudes are marked in
                   # Figs. 4-5, whose captions fix sigma1 = -0.005 (Fig. 5); px = 1 + sigma1 (35)
  sigma2: -0.03    # likewise, Fig. 4 caption "sigma2 = -0.03"; p2 = w + sigma2 (35)
coefficients: derived   # the slow-flow coefficient set (see README: coefficient sets)
