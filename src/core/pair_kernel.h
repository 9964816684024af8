// The vectorized pair pass (internal): the pair law of pair_law-inl.h over
// Highway vectors, compiled for each instruction set Highway knows and
// dispatched at run time to the best one the CPU has (pair_kernel.cpp).
// Every candidate is computed and the non-touching ones are masked, so it
// pays only when enough candidates touch (contacts.cpp decides).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "contact_law.h"
#include "loader_dem/state.h"
#include "scratch.h"

namespace loader_dem {

struct PairKernelArgs {
  // Per disc: spin [rad/s], radius [m], and position [m] and velocity
  // [m/s] packed in rows (pack_disc_rows).
  const double *om, *rad;
  const DiscRow* rows;
  // Per slot q < n: the discs and the State::pairs entry of the pair.
  const int32_t *pi, *pj, *act;
  PairContact* hist;  // State::pairs: the history, advanced in place (separation clears it)
  ContactParams par;
  double dt;        // [s]
  double fn_floor;  // normal_force_floor(par) [N]
  int64_t n;
  // Out, per slot: the slot and the normal force [N] (-inf when not touching).
  Scratch::PairForce* out;
  double* fn;
  // Out: the largest overlap / smaller radius [-] and the touching count.
  double worst;
  int64_t touching;
};

// Runs the pair law for slots [0, n) on the chosen instruction set.
void pair_kernel(PairKernelArgs& a);

// Scratch::disc_rows from the state's positions and velocities.
void pack_disc_rows(const State& s, std::vector<DiscRow>& rows);

// The rows of the listed discs only (rows holds every disc already).
void pack_listed_rows(const State& s, const std::vector<int32_t>& list, std::vector<DiscRow>& rows);

// Whether some k < n has (x[k] - x0[k])^2 + (y[k] - y0[k])^2 > lim [m^2]
// (the neighbour stage's moved-past test, in vectors).
bool any_moved_past(const double* x, const double* y, const double* x0, const double* y0, int64_t n, double lim);

// The largest (x[k] - x0[k])^2 + (y[k] - y0[k])^2 over k < n [m^2] (0 for
// n = 0), or NaN if any of them is NaN.
double max_moved_sq(const double* x, const double* y, const double* x0, const double* y0, int64_t n);

// max_moved_sq over the vectors of discs (of the lane count pair_kernel
// runs with) that hold a disc with flag[k] != 0 (Scratch::awake_flag), and
// over the flagged discs of the tail: where the discs of the vectors
// skipped have not moved (sleepers since the last slot build), the same
// answer.
double max_moved_sq_awake(const double* x, const double* y, const double* x0, const double* y0, const double* flag,
                          int64_t n);

// max_moved_sq over the listed discs only (Scratch::awake), one by one:
// where the discs left out have not moved, the same answer.
double max_moved_sq_listed(const double* x, const double* y, const double* x0, const double* y0,
                           const std::vector<int32_t>& list);

// Highway's name of the instruction set pair_kernel runs on now.
const char* pair_kernel_target();

// The names of the instruction sets pair_kernel is compiled for and this
// CPU has, best first.
std::vector<std::string> pair_kernel_targets();

// Makes pair_kernel run on the named one of those from now on (benchmarks
// and tests; process-wide), or with "" on the best again. False, changing
// nothing, for a name not in pair_kernel_targets().
bool force_pair_kernel_target(const std::string& name);

// Whether the vectorized pass is faster than the scalar one on that
// instruction set (bench/results/pair_kernel.md).
bool pair_kernel_pays();

}  // namespace loader_dem
