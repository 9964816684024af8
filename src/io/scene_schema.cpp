// The one list of scene keys. Keep config/paper.yaml in step with it (a test
// checks that every key here is documented there).
#include <limits>

#include "loader_dem/scene_file.h"

namespace loader_dem {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

const std::vector<SchemaKey>& scene_schema() {
  using K = KeyType;
  static const std::vector<SchemaKey> keys = {
    {"material.density", K::kNumber, "2500", 1e-3, 1e6, "", "kg/m^3", "particle density (Table 1: 2.5 g/cm^3)"},
    {"material.friction_particle", K::kNumber, "0.93", 0, 10, "", "-", "Coulomb friction particle-particle (Table 1)"},
    {"material.friction_bucket", K::kNumber, "0.59", 0, 10, "", "-", "Coulomb friction particle-bucket (Table 1)"},
    {"material.friction_wall", K::kNumber, "0.59", 0, 10, "", "-", "Coulomb friction particle-static wall"},
    {"material.k_n", K::kNumber, "5.0e5", 1e-6, 1e12, "", "N/m", "normal spring constant (Table 1: 5.0e8 g/s^2)"},
    {"material.k_s", K::kNumber, "5.0e5", 1e-6, 1e12, "", "N/m", "tangential spring constant (Table 1 value reused)"},
    {"material.eta_n", K::kNumber, "8.0", 0, 1e9, "", "N*s/m", "normal dashpot (Table 1: 8000 g/s)"},
    {"material.eta_s", K::kNumber, "8.0", 0, 1e9, "", "N*s/m", "tangential dashpot (Table 1 value reused)"},
    {"material.air_drag", K::kNumber, "0.1", 0, 1e6, "", "N*s/m", "linear drag on each disc's velocity (Table 1: 100 g/s)"},
    {"material.no_tension", K::kBool, "true", 0, 0, "", "-", "clip the normal force at zero (false: paper's literal rule)"},
    {"material.rolling_friction", K::kNumber, "0.0", 0, 1, "", "-", "rolling resistance mu_r (Ai et al. 2011); 0 = off, the paper's model"},
    {"material.rolling_damping_ratio", K::kNumber, "0.3", 0, 1, "", "-", "rolling dashpot, fraction of critical for a disc rolling on a wall or the bucket (docs/physics.md)"},
    {"material.mass_model", K::kChoice, "sphere", 0, 0, "sphere|disc", "-", "sphere of diameter d in a slice of thickness d, or disc of thickness material.thickness"},
    {"material.thickness", K::kNumber, "0.012", 1e-9, 100, "", "m", "slice thickness for mass_model disc"},
    {"material.slice_thickness", K::kNumberOrAuto, "auto", 1e-9, 100, "", "m",
     "t in F_W = F_slice * W / t; auto: material.thickness for disc, else pile.diameter, or a list's mean diameter"},
    {"gravity", K::kNumber, "9.81", 0, 1000, "", "m/s^2", "gravity, acting along -y"},
    {"time.dt", K::kNumber, "profile", 1e-9, 1e-2, "", "s",
     "time step; profile: numerics.profile's (paper: 1e-5, Table 1); auto: contact time / 10 within the guard's limit"},
    {"time.allow_unsafe_dt", K::kBool, "false", 0, 0, "", "-", "accept dt above the guard's safe limit (logged)"},
    {"numerics.profile", K::kChoice, "paper", 0, 0, "paper|fast", "-",
     "paper: Table 1's dt; fast: dt at 0.8 x the critical step, guard and sleep set for it; keys set to a value win"},
    {"time.duration", K::kNumber, "0", 0, 1e6, "", "s", "simulated time; 0 = until the bucket motion ends"},
    {"particles.source", K::kChoice, "pile", 0, 0, "pile|list", "-", "generate a pile or read particles.list"},
    {"particles.list", K::kList, "[]", 0, 0, "", "m, m/s, rad/s", "explicit discs: [x, y, r, vx, vy, omega] each"},
    {"pile.count", K::kInteger, "374", 1, 2e6, "", "-", "number of discs (Table 1)"},
    {"pile.diameter", K::kNumber, "0.012", 1e-6, 10, "", "m", "mean disc diameter (Table 1)"},
    {"pile.size_spread", K::kNumber, "0.02", 0, 0.9, "", "-", "random packing: diameters uniform in d*(1 +- spread/2); hex: in d*(1 - spread, 1]"},
    {"pile.size_distribution", K::kChoice, "uniform", 0, 0, "uniform|bidisperse", "-",
     "uniform: pile.size_spread; bidisperse (random packing): two diameters, number-mean pile.diameter"},
    {"pile.size_ratio", K::kNumber, "1.5", 1, 10, "", "-", "bidisperse: large over small diameter, above 1"},
    {"pile.large_fraction", K::kNumber, "0.5", 0, 1, "", "-", "bidisperse: number fraction of large discs, in (0, 1)"},
    {"pile.slope_deg", K::kNumber, "34", 1, 80, "", "deg", "designed slope (Table 1)"},
    {"pile.packing", K::kChoice, "hex", 0, 0, "hex|random", "-", "hexagonal lattice cut to the slope, or random pour cut to the slope"},
    {"pile.seed", K::kInteger, "1", 0, 9.0e15, "", "-", "random seed for the random packing and size spread"},
    {"pile.toe_x", K::kNumber, "0.0", -1e3, 1e3, "", "m", "designed toe: where the slope meets the floor"},
    {"pile.floor_y", K::kNumber, "0.0", -1e3, 1e3, "", "m", "floor height"},
    {"pile.settle_time", K::kNumber, "3.0", 0, 100, "", "s", "longest settling after the cut"},
    {"pile.settle_speed", K::kNumber, "2.0e-3", 0, 10, "", "m/s", "settled once every disc stays slower for 50 ms"},
    {"walls", K::kList, "auto", 0, 0, "", "m", "static polylines [[x, y], ...] each, or auto: floor and back wall of the pile"},
    {"bucket.enabled", K::kBool, "true", 0, 0, "", "-", "simulate the bucket"},
    {"bucket.shape", K::kList, "[[0, 0], [-0.1, 0.005], [-0.1, 0.08], [-0.075, 0.095]]", 0, 0, "", "m",
     "outline in the bucket frame: tip (origin), heel, back wall top, rim end"},
    {"bucket.width", K::kNumber, "0.2", 1e-6, 100, "", "m", "real bucket width W: F_W = F_slice * W / t"},
    {"motion.plan", K::kChoice, "scoop", 0, 0, "scoop|waypoints|none", "-", "penetrate-then-lift, timed waypoints, or parked"},
    {"motion.penetration_speed", K::kNumber, "0.05", 1e-6, 100, "", "m/s", "horizontal penetration speed (paper: 5 cm/s)"},
    {"motion.lift_speed", K::kNumber, "0.05", 1e-6, 100, "", "m/s", "lift speed along the lift line (paper: 5 cm/s)"},
    {"motion.lift_angle_deg", K::kNumber, "90", 1, 179, "", "deg", "lift direction theta from horizontal"},
    {"motion.depth", K::kNumber, "0", 0, 100, "", "m", "penetration D past the toe; 0 = scooped area equals bucket area"},
    {"motion.start_gap", K::kNumber, "0.02", 0, 100, "", "m", "tip starts this far before the pile"},
    {"motion.waypoints", K::kList, "[]", 0, 0, "", "s, m, m, rad", "for plan waypoints: [t, x, y, angle] each, tip pose"},
    {"output.force_rate", K::kNumber, "1000", 1e-3, 1e6, "", "Hz", "forces.csv rows per simulated second (mean over each interval)"},
    {"output.particle_rate", K::kNumber, "20", 0, 1e6, "", "Hz", "particles.csv snapshots per simulated second; 0 = none"},
    {"regions.still_d", K::kNumber, "0.5", 0, 1e3, "", "diameters", "a disc that moved less than this over a phase is still (region 3)"},
    {"regions.follow_d", K::kNumber, "1.0", 0, 1e3, "", "diameters", "a displacement within this of the bucket tip's is with the bucket (region 1)"},
    {"regions.follow_angle_deg", K::kNumber, "15", 0, 90, "", "deg", "so is one pointing within this of the tip's direction (region 1)"},
    {"regions.plane_residual_d", K::kNumber, "1.0", 0, 1e3, "", "diameters", "failure plane: an rms residual above this is not a line"},
    {"earthmoving.phi_deg", K::kNumber, "24", 0.1, 89, "", "deg", "bulk friction angle of the disc assembly for the FEE (docs/science.md)"},
    {"earthmoving.blade_angle_deg", K::kNumber, "90", 1, 179, "", "deg", "FEE blade angle alpha from the horizontal: the bucket's back wall"},
    {"earthmoving.bin_width", K::kNumber, "0.1", 1e-3, 10, "", "-", "X/L bin width of the DEM/FEE force comparison"},
    {"domain.x_min", K::kNumber, "-0.5", -1e6, 1e6, "", "m", "discs leaving this box are removed"},
    {"domain.x_max", K::kNumber, "1.5", -1e6, 1e6, "", "m", ""},
    {"domain.y_min", K::kNumber, "-0.2", -1e6, 1e6, "", "m", ""},
    {"domain.y_max", K::kNumber, "1.5", -1e6, 1e6, "", "m", ""},
    {"neighbour.skin", K::kNumber, "0.002", 0, 10, "", "m", "Verlet skin; lists rebuild after skin/2 of motion"},
    {"neighbour.rebuild_every", K::kInteger, "0", 0, 1e6, "", "steps", "0: rebuild after skin/2 of motion (exact); N: every N steps, unchecked"},
    {"parallel.threads", K::kInteger, "1", 1, 256, "", "-", "worker threads for the step; results are identical for any count"},
    {"parallel.min_contacts", K::kInteger, "16000", 0, 1e9, "", "-", "loops with fewer items run on one thread"},
    {"guard.policy", K::kChoice, "recover", 0, 0, "recover|stop", "-", "on a blow-up: roll back and retry with a smaller dt, or stop"},
    {"guard.max_overlap_ratio", K::kNumber, "0.2", 1e-6, 1, "", "-", "overlap / radius beyond this is a blow-up"},
    {"guard.max_bucket_speed", K::kNumber, "2.0", 1e-6, 1e3, "", "m/s", "bucket commands are followed at most this fast"},
    {"guard.max_bucket_rate", K::kNumber, "10.0", 1e-6, 1e3, "", "rad/s", "and turned at most this fast"},
    {"guard.max_removed_fraction", K::kNumber, "0.5", 0, 1, "", "-",
     "a run that loses more of its discs than this fraction (leaving the domain), or all of them, fails"},
    {"sleep.enabled", K::kBool, "true", 0, 0, "", "-", "stop integrating resting discs far from the bucket"},
    {"sleep.speed", K::kNumber, "profile", 0, 10, "", "m/s",
     "a disc slower than this is resting; profile: numerics.profile's (paper: 2e-3)"},
    {"sleep.time", K::kNumber, "0.05", 0, 100, "", "s", "rest this long before sleeping"},
    {"sleep.bucket_margin", K::kNumber, "0.03", 0, 100, "", "m", "discs nearer the bucket stay awake"},
    {"sleep.wake_force", K::kNumber, "1.0", 0, 1e9, "", "N", "a pushing neighbour above this force wakes a sleeper; 0 = speed only"},
    {"energy.track", K::kBool, "program", 0, 0, "", "-",
     "tally the energy budget every step (read-only); program: dem_run tallies, the node, predictor and benchmarks do not"},
  };
  (void)kInf;
  return keys;
}

}  // namespace loader_dem
