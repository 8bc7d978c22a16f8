# A parameter study as one batch: every steady state and its stability on the Fig. 6 scene
# over a grid of the swing damping c2 and the detuning sigma2 (10 x 21 = 210 points), each
# point an ordinary `pendres steady` run with its own file:
#   pendres batch configs/batch.yaml --folder study/ --collect study.h5 --format json
# A re-run skips the points already complete (an interrupted batch resumes); --collect
# gathers n_states, n_stable, ... into one file with dimensions (c2, sigma2):
#   xarray.open_dataset("study.h5", engine="h5netcdf").n_stable
# The equivalent shell loop is in the README, section "Batch runs".
scene: fig6.yaml            # relative to this file: w = 0.23, sigma1 = -0.01, f2 = rx = c1 = 0.004
command: steady
options: [--all-roots]      # record every state (n_states), not only the stable ones
grid:                       # Cartesian product, first key slowest
  params.c2: {from: 0.002, to: 0.020, num: 10}    # around the fold at c2 ~ 0.015 (Fig. 6)
  params.sigma2: {from: -0.1, to: 0.0, num: 21}   # the range of the scene's sweep
output: "c2={params.c2:.4f}_sigma2={params.sigma2:+.3f}.h5"   # below the folder
folder: batch-out           # default folder of the outputs; --folder DIR picks another
