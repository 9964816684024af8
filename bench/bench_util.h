// Helpers shared by the benchmark programs.
#pragma once

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

namespace loader_dem::bench {

// Output of a shell command, trailing whitespace removed (machine and commit
// details for the result files).
inline std::string shell(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

// Creates the results folder `dir` (and its parents) if needed; false, with
// the reason on stderr, when it cannot be made or is not a folder, so that a
// benchmark fails before it runs rather than losing its results at the end.
inline bool out_dir_ready(const std::string& dir, const char* program) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (!ec && std::filesystem::is_directory(dir, ec)) return true;
  std::cerr << program << ": --out " << dir << ": cannot make a folder there"
            << (ec ? " (" + ec.message() + ")" : std::string()) << "\n";
  return false;
}

}  // namespace loader_dem::bench
