# The paper's scene ("Simulation of the resistive forces acting on the bucket
# of wheel loader by use of DEM"), Table 1 in SI units. This file is also the
# schema reference: every key a scene may hold is listed with its meaning,
# unit and default. Omitted keys take the default shown.
material:
  density: 2500             # particle density [kg/m^3], default 2500 (Table 1: 2.5 g/cm^3)
  friction_particle: 0.93   # Coulomb friction particle-particle [-], default 0.93 (Table 1)
  friction_bucket: 0.59     # Coulomb friction particle-bucket [-], default 0.59 (Table 1)
  friction_wall: 0.59       # Coulomb friction particle-floor/back wall [-], default 0.59
  k_n: 5.0e5                # normal spring constant [N/m], default 5.0e5 (Table 1: 5.0e8 g/s^2)
  k_s: 5.0e5                # tangential spring constant [N/m], default 5.0e5 (Table 1's one constant, reused)
  eta_n: 8.0                # normal dashpot [N*s/m], default 8 (Table 1: 8000 g/s)
  eta_s: 8.0                # tangential dashpot [N*s/m], default 8 (Table 1's one viscosity, reused)
  air_drag: 0.1             # linear drag on each disc's velocity [N*s/m], default 0.1 (Table 1: 100 g/s)
  no_tension: true          # clip the normal force at zero so the dashpot never pulls [bool], default true;
                            #   false = the paper's literal rule (zero only once discs separate)
  rolling_friction: 0.0     # rolling resistance mu_r [-], default 0 = off (the paper's model);
                            #   > 0 adds Ai et al. (2011) elastic-plastic spring-dashpot rolling torque
  rolling_damping_ratio: 0.3  # rolling dashpot, fraction of critical for a disc rolling on a wall or the bucket [-], default 0.3
  mass_model: sphere        # sphere | disc, default sphere: each disc weighs as a sphere of its
                            #   diameter in a slice of thickness d; disc: a disc of thickness `thickness`
  thickness: 0.012          # slice thickness for mass_model disc [m], default 0.012
  slice_thickness: auto     # t in F_W = F_slice * W / t, the slice the 2D run stands for [m], default auto:
                            #   material.thickness for mass_model disc; for sphere pile.diameter (a generated
                            #   pile) or the mean diameter of particles.list; a number sets t directly
gravity: 9.81               # gravity along -y [m/s^2], default 9.81
time:
  dt: profile               # time step [s], default profile = numerics.profile's: 1e-5 for paper (Table 1),
                            #   0.8 x the critical step for fast; a number sets it; auto = a tenth of the
                            #   lightest pair's contact period t_c, capped at the guard's safe limit
  duration: 0               # simulated time [s], default 0 = until the bucket motion ends
  allow_unsafe_dt: false    # accept dt above the guard's safe limit (the smaller of 0.5 x the critical
                            #   step and the rotational limit: 1.25e-5 s here; include/loader_dem/guard.h,
                            #   docs/stability.md) [bool], default false; the override is logged
numerics:
  profile: paper            # paper | fast, default paper: the values in this file. fast (config/fast.yaml):
                            #   dt = 0.8 x the critical step (2e-5 s here) and the guard's limit there, the
                            #   guard's energy check every 100 steps, sleep.speed at the rotational jitter of
                            #   the pile's full depth at that dt (11e-3 m/s for this pile); error within the seed
                            #   spread at 2.9x the default's speed (bench/results/results.md; docs/stability.md,
                            #   "The fast profile").
                            #   time.dt and sleep.speed say `profile` here, so --set numerics.profile=fast
                            #   gives config/fast.yaml's run; a number given to either wins over the profile
particles:
  source: pile              # pile | list, default pile
  list: []                  # for source list: [[x, y, r, vx, vy, omega], ...] in m, m/s, rad/s
pile:
  count: 374                # number of discs [-], default 374 (Table 1)
  diameter: 0.012           # mean disc diameter [m], default 0.012 (Table 1)
  size_spread: 0.02         # diameter spread [-], default 0.02: random packing d*(1 +- spread/2);
                            #   hex packing d*(1 - spread, 1] (shrinks only, so the lattice starts free of overlaps)
                            #   (size_distribution uniform only)
  size_distribution: uniform  # uniform | bidisperse [-], default uniform: diameters from size_spread (0 = all d);
                            #   bidisperse (packing random only): small and large discs, d_small = d / (1 + f
                            #   (ratio - 1)), d_large = ratio d_small, so the number-mean diameter is pile.diameter
  size_ratio: 1.5           # bidisperse: large over small diameter [-], default 1.5, in (1, 10]
  large_fraction: 0.5       # bidisperse: number fraction f of large discs [-], default 0.5, in (0, 1); the
                            #   area fraction is f ratio^2 / (1 - f + f ratio^2) (0.69 at the defaults)
  slope_deg: 34             # designed slope [deg], default 34 (Table 1)
  packing: hex              # hex | random, default hex: a hexagonal lattice cut to the slope;
                            #   random: a random pour, settled, then cut to the slope
  seed: 1                   # random seed [-], default 1
  toe_x: 0.0                # designed toe, where the slope meets the floor [m], default 0
  floor_y: 0.0              # floor height [m], default 0
  settle_time: 3.0          # longest settling after the cut [s], default 3
  settle_speed: 2.0e-3      # settled once every disc stays slower than this for 50 ms [m/s], default 2e-3
walls: auto                 # static polylines [[[x, y], ...], ...] [m], default auto:
                            #   the floor from domain.x_min to the back wall, and the back wall
bucket:
  enabled: true             # simulate the bucket [bool], default true
  shape: [[0, 0], [-0.1, 0.005], [-0.1, 0.08], [-0.075, 0.095]]
                            # outline in the bucket frame [m]: tip (the origin), heel, back wall top,
                            #   rim end; the first segment is the bottom plate, its length is L; its
                            #   heel end sits 5 mm up, so the plate is a thin wedge that lifts what it cuts
  width: 0.2                # real bucket width W [m], default 0.2: F_W = F_slice * W / t,
                            #   t = material.slice_thickness
motion:
  plan: scoop               # scoop | waypoints | none, default scoop: penetrate then lift
  penetration_speed: 0.05   # horizontal penetration speed [m/s], default 0.05 (paper)
  lift_speed: 0.05          # speed along the lift line [m/s], default 0.05 (paper)
  lift_angle_deg: 90        # lift direction theta from horizontal [deg], default 90
  depth: 0                  # penetration D past the toe [m], default 0 = scooped area equals bucket area
  start_gap: 0.02           # the tip starts this far before the pile [m], default 0.02
  waypoints: []             # for plan waypoints: [[t, x, y, angle], ...] tip pose in s, m, m, rad
output:
  force_rate: 1000          # forces.csv rows per simulated second [Hz], default 1000; each row is the
                            #   mean over its interval
  particle_rate: 20         # particles.csv snapshots per simulated second [Hz], default 20; 0 = none
regions:                    # the pile's regions over each phase (include/loader_dem/regions.h, docs/science.md)
  still_d: 0.5              # a disc that moved less than this over the phase is still, region 3 [disc diameters],
                            #   default 0.5
  follow_d: 1.0             # a disc whose displacement is within this of the bucket tip's is carried with the
                            #   bucket, region 1 [disc diameters], default 1
  follow_angle_deg: 15      # so is one whose displacement points within this of the tip's direction (pushed
                            #   along), region 1 [deg], default 15; otherwise region 2 if it moved up (penetration)
                            #   or down (lift), else "other" (0)
  plane_residual_d: 1.0     # the failure plane fitted through the tip is "not a line" when its rms residual
                            #   exceeds this [mean disc diameters], default 1
earthmoving:                # the Fundamental Earthmoving Equation the run is compared with (docs/science.md)
  phi_deg: 24               # bulk friction angle of the disc assembly [deg], default 24: the angle of repose
                            #   of a collapsed 60 deg pile of the paper's discs (docs/science.md), not atan(mu)
  blade_angle_deg: 90       # blade angle alpha from the horizontal [deg], default 90: the bucket's back wall
  bin_width: 0.1            # X/L bin width of the DEM/FEE force ratio [-], default 0.1
domain:                     # discs leaving this box are removed and counted [m]
  x_min: -0.5               # default -0.5
  x_max: 1.5                # default 1.5
  y_min: -0.2               # default -0.2
  y_max: 1.5                # default 1.5
neighbour:
  skin: 0.002               # Verlet skin [m], default 0.002; lists rebuild after skin/2 of motion
  rebuild_every: 0          # rebuild policy [steps], default 0: rebuild once an awake disc has moved skin/2
                            #   (checked every step, no contact missed). N > 0: rebuild every N steps
                            #   unchecked (LAMMPS "neigh_modify every N check no"): no per-step check,
                            #   but a disc travelling skin/2 within N steps misses contacts until then
guard:                      # blow-up detection and recovery (include/loader_dem/guard.h)
  policy: recover           # recover | stop, default recover: roll back to the last good state (kept
                            #   every 1 ms) and retry with half the dt for 20 ms; stop: end with an error
  max_overlap_ratio: 0.2    # overlap / radius beyond this is a blow-up [-], default 0.2
  max_bucket_speed: 2.0     # bucket commands are followed at most this fast [m/s], default 2
  max_bucket_rate: 10.0     # and turned at most this fast [rad/s], default 10
  max_removed_fraction: 0.5 # a run that loses more than this fraction of its discs through the domain's
                            #   bounds, or all of them, is an error (dem_run exits 1, summary.json says so)
                            #   [-], default 0.5
parallel:
  threads: 1                # worker threads for the step [-], default 1; results are the same bytes
                            #   for any count (fixed chunks, sums in a fixed order)
  min_contacts: 16000       # loops with fewer items than this run on one thread [-], default 16000 (bench/results/speed_rules.md)
sleep:
  enabled: true             # stop integrating resting discs far from the bucket [bool], default true
                            #   (bench/results: error within the seed spread at half the integrated discs)
  speed: profile            # a disc slower than this is resting [m/s], default profile = numerics.profile's:
                            #   2e-3 for paper; for fast the rotational jitter at its dt at the pile's full
                            #   depth. 5e-3 is faster and within the seed spread on the paper scene, but biases
                            #   a slowly pushed bed (bench/peers: +48 % blade force in the second half against sleep off)
  time: 0.05                # rest this long before sleeping [s], default 0.05
  bucket_margin: 0.03       # discs nearer the bucket than this stay awake [m], default 0.03. The scan for
                            #   them runs each time the bucket has moved margin/10, so discs fall asleep
                            #   only beyond 1.1 x the margin and wake within it
  wake_force: 1.0           # an awake neighbour pushing harder than this wakes a sleeper even when it moves
                            #   slower than speed [N], default 1 (about 45 weights of a 12 mm disc: above the
                            #   resting contact forces of the paper's pile, below a push; scale it with the
                            #   pile's depth and disc weight); 0 = speed only, which lets a slow push through
                            #   a packed pile jam against sleepers (docs/stability.md)
energy:
  track: program            # tally the energy budget every step [bool or program], default program: the
                            #   program chooses: dem_run tallies, the node, ~predict, predict_batch and the
                            #   benchmarks do not. true or false here (or --set) wins everywhere. The tally
                            #   evaluates every contact's law a second time (read-only: the trajectory is the
                            #   same bits) and costs more than the 3 % that would make it free
                            #   (bench/results/energy_budget.md). With it, dem_run writes
                            #   energy.csv and summary.json's "energy" block (docs/science.md, "The energy budget")
