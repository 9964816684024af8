// Writes the checkpoint fuzzer's seed corpus: a few small, valid
// checkpoints of fuzz_model() (empty, discs resting on the floor with
// contacts, a bucket in contact, sleepers), plus truncated and foreign
// variants. Run once; the output is committed under fuzz/corpus/checkpoint.
//   make_checkpoint_seeds DIR
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include "fuzz_model.h"
#include "loader_dem/checkpoint.h"
#include "stages.h"

using namespace loader_dem;

namespace {

void write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string bytes_of(const Model& m, const State& s) {
  std::ostringstream o;
  write_checkpoint(o, m, s);
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_checkpoint_seeds DIR\n";
    return 2;
  }
  const std::string dir = argv[1];
  const Model m = fuzz_model();
  State s;
  s.bucket = s.bucket_prev = BucketPose{-0.3, 0.0, 0.0};
  write(dir + "/empty.ckp", bytes_of(m, s));
  // Three discs in a heap on the floor, stepped so lists and contacts exist.
  s.add_particle(m, 0.0, 0.006, 0.006);
  s.add_particle(m, 0.0121, 0.006, 0.006);
  s.add_particle(m, 0.006, 0.0165, 0.006, 0.01, 0.0, 0.5);
  Scratch sc;
  for (int k = 0; k < 200; ++k) step(m, s, sc, s.bucket);
  write(dir + "/heap3.ckp", bytes_of(m, s));
  // The bucket tip pushing the heap.
  State b = s;
  Scratch sb;
  for (int k = 0; k < 200; ++k) step(m, b, sb, BucketPose{-0.004 + 2e-5 * k, 0.0, 0.0});
  write(dir + "/bucket_contact.ckp", bytes_of(m, b));
  // A sleeper.
  State z = s;
  z.asleep[0] = 1;
  z.rest_time[0] = 0.1f;
  write(dir + "/asleep.ckp", bytes_of(m, z));
  // Bad ones: truncated, and from another model.
  const std::string good = bytes_of(m, b);
  write(dir + "/truncated.ckp", good.substr(0, good.size() / 2));
  Model other = m;
  other.dt = 2e-5;
  write(dir + "/other_model.ckp", bytes_of(other, b));
  std::cout << "wrote seeds to " << dir << "\n";
  return 0;
}
