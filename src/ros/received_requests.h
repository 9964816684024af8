// ~predict and ~predict_batch requests as the node receives them: the same
// service (type, MD5, definition on the wire), read by a deserializer that
// allocates an array only when the bytes left can hold the count announced.
// The stock one sizes every vector from its count first, so a request of 4
// bytes announcing 1e7 trajectories made the node allocate them (and
// roscpp log an error for each such call). A malformed request is answered
// with success false instead.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include <ros/service_traits.h>

#include "loader_dem/Predict.h"
#include "loader_dem/PredictBatch.h"
#include "received_wire.h"

namespace loader_dem {

struct ReceivedPredictRequest {
  loader_dem::Predict::Request req;
  std::string malformed;  // why the request could not be read; empty when read whole
};

struct ReceivedPredictBatchRequest {
  loader_dem::PredictBatch::Request req;
  std::string malformed;
};

namespace wire {

constexpr std::size_t kWaypointBytes = 8 + 3 * 8;        // duration, x, z, pitch
constexpr std::size_t kTrajectoryMinBytes = 4 + 8 + 4 + 4;  // seq, stamp, frame_id length, count
constexpr std::size_t kStringMinBytes = 4;               // its length

template <class Stream>
void read_trajectory(Stream& s, loader_dem::BucketTrajectory& t) {
  s.next(t.header);
  t.waypoints.resize(checked_count(s, kWaypointBytes));
  for (auto& w : t.waypoints) s.next(w);
}

}  // namespace wire
}  // namespace loader_dem

namespace ros {
namespace message_traits {

LOADER_DEM_RECEIVED_TRAITS(loader_dem::ReceivedPredictRequest, loader_dem::PredictRequest)
LOADER_DEM_RECEIVED_TRAITS(loader_dem::ReceivedPredictBatchRequest, loader_dem::PredictBatchRequest)

}  // namespace message_traits

namespace service_traits {

template <>
struct MD5Sum<loader_dem::ReceivedPredictRequest> : MD5Sum<loader_dem::PredictRequest> {};
template <>
struct DataType<loader_dem::ReceivedPredictRequest> : DataType<loader_dem::PredictRequest> {};
template <>
struct MD5Sum<loader_dem::ReceivedPredictBatchRequest> : MD5Sum<loader_dem::PredictBatchRequest> {};
template <>
struct DataType<loader_dem::ReceivedPredictBatchRequest> : DataType<loader_dem::PredictBatchRequest> {};

}  // namespace service_traits

namespace serialization {

// Read only: the node never sends these.
template <>
struct Serializer<loader_dem::ReceivedPredictRequest> {
  template <typename Stream>
  static void read(Stream& s, loader_dem::ReceivedPredictRequest& m) {
    m.malformed.clear();
    try {
      loader_dem::wire::read_trajectory(s, m.req.trajectory);
      s.next(m.req.extra_time);
      s.next(m.req.sample_rate);
    } catch (const StreamOverrunException& e) {
      m.req = loader_dem::Predict::Request();
      m.malformed = e.what();
    }
  }
};

template <>
struct Serializer<loader_dem::ReceivedPredictBatchRequest> {
  template <typename Stream>
  static void read(Stream& s, loader_dem::ReceivedPredictBatchRequest& m) {
    m.malformed.clear();
    try {
      m.req.trajectories.resize(loader_dem::wire::checked_count(s, loader_dem::wire::kTrajectoryMinBytes));
      for (auto& t : m.req.trajectories) loader_dem::wire::read_trajectory(s, t);
      m.req.ids.resize(loader_dem::wire::checked_count(s, loader_dem::wire::kStringMinBytes));
      for (auto& id : m.req.ids) s.next(id);
      s.next(m.req.extra_time);
      s.next(m.req.sample_rate);
      s.next(m.req.share_tolerance);
    } catch (const StreamOverrunException& e) {
      m.req = loader_dem::PredictBatch::Request();
      m.malformed = e.what();
    }
  }
};

}  // namespace serialization
}  // namespace ros
