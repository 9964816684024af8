// The immutable half of a simulation: material, geometry and numerical
// settings. A Model is built once (from a scene file or in code) and then only
// read by the step stages; everything that changes lives in State.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

namespace loader_dem {

using Vec2 = Eigen::Vector2d;

// How a disc's mass and inertia follow from its radius.
enum class MassModel {
  kSphere,  // m = rho 4/3 pi r^3, I = 2/5 m r^2; slice thickness = mean diameter
  kDisc,    // m = rho pi r^2 t,   I = 1/2 m r^2; slice thickness = t
};

// Contact law parameters (Table 1 of the paper, in SI). Particle-particle
// and particle-wall pairs share the springs and dashpots and differ in friction.
struct Material {
  double density = 2500.0;          // particle density [kg/m^3]
  double friction_particle = 0.93;  // Coulomb coefficient particle-particle [-]
  double friction_bucket = 0.59;    // Coulomb coefficient particle-bucket [-]
  double friction_wall = 0.59;      // Coulomb coefficient particle-static wall [-]
  double k_n = 5.0e5;               // normal spring constant [N/m]
  double k_s = 5.0e5;               // tangential spring constant [N/m]
  double eta_n = 8.0;               // normal dashpot coefficient [N*s/m]
  double eta_s = 8.0;               // tangential dashpot coefficient [N*s/m]
  double air_drag = 0.1;            // linear drag on each disc's velocity [N*s/m]
  // true: f_n = max(0, k_n d + eta_n v) - the dashpot never pulls.
  // false: the paper's literal rule - force vanishes only once the discs
  // separate, so the dashpot may pull while they still overlap.
  bool no_tension = true;
  // Rolling resistance (Ai et al. 2011, elastic-plastic spring-dashpot,
  // "model C"). 0 disables it, which is the paper's model.
  double rolling_friction = 0.0;        // rolling friction coefficient mu_r [-]
  double rolling_damping_ratio = 0.3;   // rolling dashpot as a fraction of critical [-]
  MassModel mass_model = MassModel::kSphere;
  double thickness = 0.012;  // slice thickness for MassModel::kDisc [m]
};

// An open polyline: a static wall or the bucket outline.
struct Polyline {
  std::vector<Vec2> points;  // vertices [m]
  int segments() const { return points.size() < 2 ? 0 : int(points.size()) - 1; }
};

// The bucket outline in the bucket frame: origin at the tip, x towards the
// opening. points[0] must be the tip and points[1] the heel, so the first
// segment is the bottom plate of length L. The defaults are the scene
// schema's (src/io/scene_schema.cpp); test_scene checks that they agree.
struct BucketShape {
  // [m], bucket frame: tip, heel, back wall top, rim end
  Polyline outline{{Vec2(0.0, 0.0), Vec2(-0.1, 0.005), Vec2(-0.1, 0.08), Vec2(-0.075, 0.095)}};
  double width = 0.2;   // real bucket width W used to scale slice forces [m]
  double bottom_length() const;  // L [m]
  double area() const;           // area enclosed by the outline and the chord rim-tip [m^2]
};

// Axis-aligned box outside which particles are removed (they left the scene).
struct Domain {
  double x_min = -0.5, x_max = 1.5;  // [m]
  double y_min = -0.2, y_max = 1.5;  // [m]
};

struct NeighbourParams {
  double skin = 0.002;  // Verlet skin added to the contact distance [m]
  // Rebuild policy. 0: rebuild when an awake disc has moved skin/2 from its
  // anchor (checked every step; no contact is ever missed). N > 0: rebuild
  // every N steps without checking, as LAMMPS' "neigh_modify every N check
  // no": no per-step check, but a disc that travels skin/2 within N steps
  // can miss a contact until the next rebuild.
  int rebuild_every = 0;  // [steps]
};

// How the step uses the CPU. Results are the same bytes for any thread count.
struct ParallelParams {
  int threads = 1;            // worker threads [-]
  int min_contacts = 16000;   // below this many candidates a loop runs on one thread [-]
};

// Sleeping: resting discs far from the bucket stop being integrated.
struct SleepParams {
  bool enabled = true;
  double speed = 2e-3;       // a disc slower than this counts as resting [m/s]
  double time = 0.05;        // it must rest this long before it sleeps [s]
  double bucket_margin = 0.03;  // discs nearer the bucket than this stay awake [m]
  // An awake neighbour pushing harder than this wakes a sleeper even when it
  // moves slower than `speed` (a slow push through a packed pile) [N]; 0 = speed only.
  double wake_force = 1.0;
};

// The energy budget (energy_budget.h): tally the bucket's work and every
// dissipation while stepping. Read-only: the trajectory is the same bits
// with it on or off.
struct EnergyParams {
  bool track = false;  // off by default: it costs a second pass over the contacts (docs/science.md)
};

// Which accuracy the numerical settings aim at (numerics.profile;
// docs/stability.md, "The fast profile").
enum class Profile {
  kPaper,  // the paper's dt, the guard's conservative time-step limit
  kFast,   // dt near the stability bound, the guard and sleep set for it
};

// A default-constructed Model is what an empty scene file loads (before
// prepare_scene resolves the automatic walls): every default below equals
// the scene schema's, and test_scene checks it field by field.
struct Model {
  Material material;
  Vec2 gravity{0.0, -9.81};       // [m/s^2]
  double dt = 1e-5;               // time step [s]
  Profile profile = Profile::kPaper;  // sets the time-step limit (timestep.h)
  std::vector<Polyline> walls;    // static walls (floor, back wall)
  BucketShape bucket;
  bool has_bucket = true;
  Domain domain;
  NeighbourParams neighbour;
  SleepParams sleep;
  ParallelParams parallel;
  EnergyParams energy;
  double slice_thickness = 0.012;  // t in F_W = F_slice * W / t [m]

  int static_segments() const;     // total segments over all static walls
  // Static segment k, numbered wall after wall, as (wall, segment of that
  // wall); (-1, -1) when k is out of range. Read from `walls` on each call,
  // so a model whose walls are set in code needs no extra step.
  std::pair<int, int> static_segment(int k) const;
  // Mass [kg] and moment of inertia [kg*m^2] of a disc of radius r [m].
  double mass(double r) const;
  double inertia(double r) const;
  // I / (m r^2): 2/5 for sphere inertia, 1/2 for a disc.
  double inertia_factor() const;
};

// Empty when the model's numbers can be stepped (finite, and positive or
// non-negative as the law needs: a zero k_s divides the sliding spring,
// a zero dt never advances), else what is wrong, naming the field. A scene
// file's schema holds tighter ranges; this is for models built in code.
std::string model_problem(const Model& m);

// F_W / F_slice = W / t [-]: the 2D slice's force scaled to the bucket's width.
inline double width_scale(const Model& m) { return m.bucket.width / m.slice_thickness; }

}  // namespace loader_dem
