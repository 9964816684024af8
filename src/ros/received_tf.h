// A /tf or /tf_static message as the node receives it: a
// tf2_msgs/TFMessage (same type name, MD5 and definition on the wire) whose
// transforms are deserialized only when the bytes sent can hold the count
// it announces. The stock deserializer allocates and fills a vector of
// every transform the count says (4 bytes can say 4e9) before reading one,
// so a message of a few bytes made the node allocate gigabytes. A
// TransformStamped takes at least kMinTransformBytes on the wire, so what
// this one allocates stays within a small multiple of what roscpp has
// already read.
#pragma once

#include <cstddef>
#include <cstdint>

#include <ros/serialization.h>
#include <tf2_msgs/TFMessage.h>

#include "received_wire.h"

namespace loader_dem {

struct ReceivedTf {
  tf2_msgs::TFMessage msg;   // transforms left empty when truncated
  uint32_t count = 0;        // the count as sent
  bool truncated = false;    // fewer bytes than the count, or a field, needs
  // header (seq, stamp, frame_id length), child_frame_id length, 7 doubles [bytes]
  static constexpr std::size_t kMinTransformBytes = 4 + 8 + 4 + 4 + 7 * 8;
};

}  // namespace loader_dem

namespace ros {
namespace message_traits {

LOADER_DEM_RECEIVED_TRAITS(loader_dem::ReceivedTf, tf2_msgs::TFMessage)

}  // namespace message_traits

namespace serialization {

// Read only: the node never publishes this type.
template <>
struct Serializer<loader_dem::ReceivedTf> {
  template <typename Stream>
  static void read(Stream& stream, loader_dem::ReceivedTf& m) {
    m.msg.transforms.clear();
    m.count = 0;
    m.truncated = false;
    try {
      stream.next(m.count);
      if (std::size_t(stream.getLength()) / loader_dem::ReceivedTf::kMinTransformBytes < m.count) {
        m.truncated = true;
        return;
      }
      m.msg.transforms.resize(m.count);
      for (auto& t : m.msg.transforms) stream.next(t);
    } catch (const StreamOverrunException&) {
      // A frame id longer than the bytes left: malformed, dropped whole
      // here rather than logged by roscpp for every such message.
      m.msg.transforms.clear();
      m.truncated = true;
    }
  }
};

}  // namespace serialization
}  // namespace ros
