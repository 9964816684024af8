// What the node's own deserializers (received_trajectory.h, received_tf.h,
// received_requests.h) share: a received type takes the stock message's
// identity on the wire, and an array count is trusted only as far as the
// bytes left can hold it. The stock deserializers size every vector from
// its count first, and 4 bytes of count can say 4e9.
#pragma once

#include <cstddef>
#include <cstdint>

#include <ros/message_traits.h>
#include <ros/serialization.h>

// MD5, type name and definition of `Received` are those of `Stock`; use
// inside namespace ros::message_traits.
#define LOADER_DEM_RECEIVED_TRAITS(Received, Stock)                   \
  template <>                                                         \
  struct MD5Sum<Received> {                                           \
    static const char* value() { return MD5Sum<Stock>::value(); }     \
    static const char* value(const Received&) { return value(); }     \
  };                                                                  \
  template <>                                                         \
  struct DataType<Received> {                                         \
    static const char* value() { return DataType<Stock>::value(); }   \
    static const char* value(const Received&) { return value(); }     \
  };                                                                  \
  template <>                                                         \
  struct Definition<Received> {                                       \
    static const char* value() { return Definition<Stock>::value(); } \
    static const char* value(const Received&) { return value(); }     \
  };

namespace loader_dem {
namespace wire {

// A uint32 count of items taking at least `min_bytes` each on the wire;
// throws StreamOverrunException when the bytes left cannot hold them.
template <class Stream>
uint32_t checked_count(Stream& s, std::size_t min_bytes) {
  uint32_t n = 0;
  s.next(n);
  if (std::size_t(s.getLength()) / min_bytes < n)
    throw ros::serialization::StreamOverrunException("an array count larger than the request");
  return n;
}

}  // namespace wire
}  // namespace loader_dem
