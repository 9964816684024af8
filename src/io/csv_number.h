// CSV numbers for the run outputs, without a stream insertion per number.
#pragma once

#include <charconv>
#include <cstdint>
#include <string>

namespace loader_dem {

// Appends v as a stream at precision 9 writes it (printf's %.9g): the same
// bytes (test_run_output).
inline void csv_put(std::string& line, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 9);
  line.append(buf, r.ptr);
}
inline void csv_put(std::string& line, int32_t v) {
  char buf[16];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  line.append(buf, r.ptr);
}
// Appends the values comma-separated and a newline.
template <class... V>
void csv_row(std::string& line, V... v) {
  bool first = true;
  ((first ? void() : line.push_back(','), first = false, csv_put(line, v)), ...);
  line.push_back('\n');
}

}  // namespace loader_dem
