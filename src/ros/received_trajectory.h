// A bucket_trajectory as the node receives it: a BucketTrajectory (same
// type name, MD5 and definition on the wire) whose waypoints are deserialized
// only when their count is within the limit. roscpp reads the whole message
// off the socket before any callback, which nothing in the node can avoid; the
// stock deserializer would then allocate and fill a vector of every waypoint
// the count announces (32 bytes each, and the count alone, 4 bytes, can say
// 4e9) before the node could look at the size. This one reads the header and
// the count, and stops there when the count is over `max_waypoints` or more
// than the bytes actually sent.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>

#include <ros/serialization.h>

#include "loader_dem/BucketTrajectory.h"
#include "received_wire.h"

namespace loader_dem {

struct ReceivedTrajectory {
  loader_dem::BucketTrajectory msg;  // waypoints left empty unless complete and within the limit
  uint32_t waypoint_count = 0;       // the count as sent
  bool truncated = false;            // fewer bytes than the header and waypoint_count need
  // Not on the wire: set before deserializing (the subscriber's message factory).
  std::size_t max_waypoints = std::numeric_limits<std::size_t>::max();
};

}  // namespace loader_dem

namespace ros {
namespace message_traits {

LOADER_DEM_RECEIVED_TRAITS(loader_dem::ReceivedTrajectory, loader_dem::BucketTrajectory)

}  // namespace message_traits

namespace serialization {

// Read only: the node never publishes this type.
template <>
struct Serializer<loader_dem::ReceivedTrajectory> {
  template <typename Stream>
  static void read(Stream& stream, loader_dem::ReceivedTrajectory& m) {
    m.msg.waypoints.clear();
    m.waypoint_count = 0;
    m.truncated = false;
    try {
      stream.next(m.msg.header);
      stream.next(m.waypoint_count);
    } catch (const StreamOverrunException&) {
      m.truncated = true;
      return;
    }
    if (m.waypoint_count > m.max_waypoints) return;  // the rest stays unread
    const std::size_t each = serializationLength(loader_dem::BucketWaypoint());
    if (std::size_t(stream.getLength()) < m.waypoint_count * each) {
      m.truncated = true;
      return;
    }
    m.msg.waypoints.resize(m.waypoint_count);
    for (auto& w : m.msg.waypoints) stream.next(w);
  }
};

}  // namespace serialization
}  // namespace ros
