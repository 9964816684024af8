// Scene-file parse cost against the length of particles.list: time and peak
// memory of load_scene_file() for lists of N discs, each size in a fresh
// process (a forked child), so one size's peak does not hide the next.
//
//   parse_bench [--rows N]... [--out FILE.csv]
//   (default sizes 1e4, 1e5, 1e6)
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "loader_dem/scene_file.h"

namespace {

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss / 1024.0;  // ru_maxrss is in KiB on Linux
}

// Writes a list scene of n touching-free 12 mm discs on a grid, 1000 to a
// row, row by row (no large text is built and freed before the parse, which
// would then reuse those pages and hide its own peak). Returns its bytes.
double write_scene(const char* path, long n) {
  std::ofstream os(path);
  os.precision(9);
  os << "particles:\n  source: list\n  list: [";
  for (long i = 0; i < n; ++i)
    os << (i ? ", " : "") << '[' << -0.4 + 1.8 * double(i % 1000) / 1000 << ", " << 0.01 + double(i / 1000) * 0.013
       << ", 0.006, 0, 0, 0]";
  os << "]\nbucket:\n  enabled: false\nmotion:\n  plan: none\ndomain:\n  y_max: 20000\n";
  return double(os.tellp());
}

// In the child: writes the scene, parses it, prints one CSV row to `fd`.
void measure(long n, int fd) {
  char path[] = "/tmp/parse_bench_XXXXXX";
  const int tf = mkstemp(path);
  if (tf < 0) _exit(3);
  close(tf);
  const double bytes = write_scene(path, n);
  const double rss_before = peak_rss_mb();
  const auto t0 = std::chrono::steady_clock::now();
  const loader_dem::Scene s = loader_dem::load_scene_file(path);
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rss = peak_rss_mb();
  unlink(path);
  char row[256];
  const int len = std::snprintf(row, sizeof row, "%ld,%.0f,%.3f,%.1f,%.1f,%.2f,%.0f\n", long(s.particles.size()), bytes,
                                t, rss, rss_before, 1e6 * t / double(n), (rss - rss_before) * 1048576.0 / double(n));
  if (write(fd, row, size_t(len)) != len) _exit(4);
  _exit(0);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<long> sizes;
  std::string out;
  for (int k = 1; k < argc; ++k) {
    const std::string a = argv[k];
    if (a == "--rows" && k + 1 < argc) {
      sizes.push_back(std::atol(argv[++k]));
    } else if (a == "--out" && k + 1 < argc) {
      out = argv[++k];
    } else {
      std::cerr << "usage: parse_bench [--rows N]... [--out FILE.csv]\n";
      return 2;
    }
  }
  if (sizes.empty()) sizes = {10000, 100000, 1000000};
  std::ostringstream csv;
  csv << "rows,bytes,parse_s,peak_rss_mb,rss_before_parse_mb,us_per_row,parse_bytes_per_row\n";
  for (long n : sizes) {
    if (n < 1) {
      std::cerr << "parse_bench: --rows must be >= 1\n";
      return 2;
    }
    int p[2];
    if (pipe(p) != 0) return 1;
    const pid_t pid = fork();
    if (pid == 0) {
      close(p[0]);
      measure(n, p[1]);
    }
    close(p[1]);
    std::string row;
    char buf[256];
    for (ssize_t r; (r = read(p[0], buf, sizeof buf)) > 0;) row.append(buf, size_t(r));
    close(p[0]);
    int status = 0;
    waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || row.empty()) {
      std::cerr << "parse_bench: the run with " << n << " rows failed\n";
      return 1;
    }
    std::cout << row << std::flush;
    csv << row;
  }
  if (!out.empty()) std::ofstream(out) << csv.str();
  return 0;
}
