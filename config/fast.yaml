# The paper's scene (every key at its default: config/paper.yaml) stepped
# with the fast accuracy profile: dt at 0.8 x the critical step, the guard's
# check interval set for that dt, and discs sleeping below the jitter that
# dt gives a disc at the pile's full depth (docs/stability.md, "The fast
# profile"; its error against the paper's scene in bench/results/results.md).
# Keys set here or with --set override the profile's values.
numerics:
  profile: fast
