# A realistic pile next to the paper's (docs/science.md): the paper's discs,
# bucket and scoop, but a polydisperse random pour instead of the hexagonal
# lattice (monodisperse 2D discs crystallise, and a lattice pile's forces
# depend on its orientation), with rolling resistance calibrated so that the
# pile's angle of repose is the paper's 34 deg. Keys not given here take the
# defaults documented in config/paper.yaml.
material:
  rolling_friction: 0.2     # rolling resistance mu_r [-]: a 60 deg random pile of these discs collapses to
                            #   35.1 +- 2.2 deg over seeds 1-3 (docs/science.md, calibration table)
time:
  dt: auto                  # the smallest disc (0.8 d) needs a step below the paper's 1e-5 s [s]
pile:
  packing: random           # a random pour, settled, cut to the slope
  size_spread: 0.4          # diameters uniform in d (1 +- 0.2), d = 12 mm [-]
  slope_deg: 34             # designed slope [deg]
earthmoving:
  phi_deg: 35               # bulk friction angle: this pile's measured angle of repose [deg]
