// Messages a subscriber never saw, counted from gaps in header.seq.
//
// roscpp and rospy number every message a publisher sends on a topic: they
// write header.seq themselves, one more per publish, whatever the sender put
// there. A message that the subscriber's queue drops when it is full (roscpp
// drops the oldest), that a publisher's own queue drops, or that is lost with
// a connection, leaves a gap in the numbers the callback sees from that
// publisher. The first message from a publisher only sets its baseline; a
// number that does not move forward (a restarted publisher, a latched
// re-send) sets it again. A sender that forwards recorded headers unchanged
// passes on the gaps of its recording too. ROS-free; unit-tested in
// test/ros/test_plan.cpp.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

namespace loader_dem {

class SeqGaps {
 public:
  // How many messages from `publisher` are missing before the one numbered `seq`.
  uint32_t observe(const std::string& publisher, uint32_t seq) {
    // Kept by a hash of the name: a publisher names itself in its
    // connection header, at any length.
    const std::size_t key = std::hash<std::string>()(publisher);
    auto it = last_.find(key);
    if (it == last_.end()) {
      // Bounded memory under publishers that come and go: forget them all
      // (their next message only sets a baseline again).
      if (last_.size() >= kMaxPublishers) last_.clear();
      last_.emplace(key, seq);
      return 0;
    }
    const uint32_t step = seq - it->second;  // modulo 2^32: wraps around
    it->second = seq;
    if (step == 0 || step >= (1u << 31)) return 0;  // not forward: a new baseline
    return step - 1;
  }

  static constexpr std::size_t kMaxPublishers = 256;
  std::size_t publishers() const { return last_.size(); }

 private:
  std::map<std::size_t, uint32_t> last_;  // hash of the publisher's name -> last seq seen
};

}  // namespace loader_dem
