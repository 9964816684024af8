// Values a caller computes from the full state of a step the guard has not
// yet released (guard.h: on_stage, on_step, on_discard).
#pragma once

#include <cstddef>
#include <deque>
#include <utility>

namespace loader_dem {

// Values computed from the full state of a pending step, held until the
// guard releases that step or discards it: stage() from on_stage, release()
// from on_step, discard_after() from on_discard.
template <class T>
class StagedValues {
 public:
  void stage(double time, T value) { items_.emplace_back(time, std::move(value)); }
  // Hands every value staged at or before `time` to take(time, value), oldest first.
  template <class F>
  void release(double time, F take) {
    while (!items_.empty() && items_.front().first <= time) {
      take(items_.front().first, items_.front().second);
      items_.pop_front();
    }
  }
  // Drops every value staged after `time`.
  void discard_after(double time) {
    while (!items_.empty() && items_.back().first > time) items_.pop_back();
  }
  bool empty() const { return items_.empty(); }
  std::size_t size() const { return items_.size(); }

 private:
  std::deque<std::pair<double, T>> items_;
};

}  // namespace loader_dem
