#include "bag_reader.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <new>
#include <set>

#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>

#include "conversions.h"

namespace loader_dem {
namespace bag {

namespace {

using conv::num;

std::string signal_name(int sig) {
  switch (sig) {
    case SIGSEGV: return "SIGSEGV";
    case SIGBUS: return "SIGBUS";
    case SIGABRT: return "SIGABRT";
    case SIGFPE: return "SIGFPE";
    case SIGILL: return "SIGILL";
    case SIGKILL: return "SIGKILL";
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    default: return "signal " + std::to_string(sig);
  }
}

// ---------------------------------------------------------------- structure
// Bag format 2.0: "#ROSBAG V2.0\n", then records of
//   u32 header_len, header (fields: u32 len, "name=value"), u32 data_len, data.
// Every length is checked against the file before it is trusted, and every
// offset rosbag will seek to (index_pos, chunk_pos, index entries into
// uncompressed chunks) must be the start of a record of the right kind.
constexpr std::size_t kMaxHeaderBytes = 1 << 20;
constexpr uint64_t kMaxChunkInMemory = uint64_t(256) << 20;

class StructureCheck {
 public:
  StructureCheck(int fd, uint64_t size) : fd_(fd), size_(size) {}

  // "" when the bag is well formed (or not version 2.0: left to rosbag), else why not.
  std::string run() {
    try {
      check();
      return "";
    } catch (const BadInput& e) {
      return e.what();
    }
  }

 private:
  using Fields = std::map<std::string, std::string>;
  struct Record {
    uint64_t pos = 0, data_pos = 0, end = 0;
    uint32_t data_len = 0;
    uint8_t op = 0;
    Fields fields;
  };

  [[noreturn]] void fail(uint64_t pos, const std::string& why) const {
    throw BadInput("corrupted bag: record at byte " + std::to_string(pos) + ": " + why);
  }

  std::string read_at(uint64_t pos, uint64_t n) const {
    if (mem_ && pos >= mem_base_ && pos - mem_base_ <= mem_->size() && n <= mem_->size() - (pos - mem_base_))
      return mem_->substr(pos - mem_base_, n);
    std::string b(n, '\0');
    uint64_t got = 0;
    while (got < n) {
      const ssize_t r = ::pread(fd_, &b[got], n - got, off_t(pos + got));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) throw BadInput(std::string("cannot read the bag: ") + (r < 0 ? std::strerror(errno) : "short read"));
      got += uint64_t(r);
    }
    return b;
  }
  static uint32_t u32(const std::string& s, std::size_t at = 0) {
    uint32_t v = 0;
    std::memcpy(&v, s.data() + at, 4);
    return v;  // the format is little-endian, as is every platform ROS 1 runs on
  }
  static uint64_t u64(const std::string& s) {
    uint64_t v = 0;
    std::memcpy(&v, s.data(), 8);
    return v;
  }
  uint32_t field32(const Record& r, const char* name) const {
    auto it = r.fields.find(name);
    if (it == r.fields.end() || it->second.size() != 4) fail(r.pos, std::string("no 4-byte '") + name + "' field");
    return u32(it->second);
  }
  uint64_t field64(const Record& r, const char* name) const {
    auto it = r.fields.find(name);
    if (it == r.fields.end() || it->second.size() != 8) fail(r.pos, std::string("no 8-byte '") + name + "' field");
    return u64(it->second);
  }

  // The record at pos, inside [pos, limit).
  Record record(uint64_t pos, uint64_t limit) const {
    Record r;
    r.pos = pos;
    if (limit < pos || limit - pos < 4) fail(pos, "truncated: no room for the header length");
    const uint32_t hlen = u32(read_at(pos, 4));
    if (hlen > kMaxHeaderBytes) fail(pos, "implausible header length " + std::to_string(hlen));
    if (limit - pos - 4 < uint64_t(hlen) + 4)
      fail(pos, "header length " + std::to_string(hlen) + " runs past the end of its container");
    const std::string h = read_at(pos + 4, hlen);
    const uint32_t dlen = u32(read_at(pos + 4 + hlen, 4));
    r.data_pos = pos + 8 + hlen;
    if (limit - r.data_pos < dlen)
      fail(pos, "data length " + std::to_string(dlen) + " runs past the end of its container");
    r.data_len = dlen;
    r.end = r.data_pos + dlen;
    std::size_t at = 0;
    while (at < h.size()) {
      if (h.size() - at < 4) fail(pos, "truncated header field");
      const uint32_t flen = u32(h, at);
      at += 4;
      if (flen > h.size() - at) fail(pos, "header field length " + std::to_string(flen) + " runs past the header");
      const std::string f = h.substr(at, flen);
      at += flen;
      const auto eq = f.find('=');
      if (eq == std::string::npos) fail(pos, "header field without '='");
      r.fields[f.substr(0, eq)] = f.substr(eq + 1);
    }
    auto op = r.fields.find("op");
    if (op == r.fields.end() || op->second.size() != 1) fail(pos, "no 'op' field");
    r.op = uint8_t(op->second[0]);
    return r;
  }

  void check() {
    static const char kMagic[] = "#ROSBAG V2.0\n";
    const uint64_t magic_len = sizeof kMagic - 1;
    if (size_ < 9) throw BadInput("not a ROS bag: " + std::to_string(size_) + " bytes");
    const std::string head = read_at(0, std::min<uint64_t>(size_, magic_len));
    if (head.compare(0, 9, "#ROSBAG V") != 0) throw BadInput("not a ROS bag (no '#ROSBAG V' line)");
    if (head != kMagic) return;  // an older format: rosbag's own checks (in the reader process)
    const Record bag = record(magic_len, size_);
    if (bag.op != 0x03) fail(bag.pos, "the first record is not the bag header");
    const uint64_t index_pos = field64(bag, "index_pos");
    const uint32_t conn_count = field32(bag, "conn_count");
    const uint32_t chunk_count = field32(bag, "chunk_count");
    if (index_pos == 0) throw BadInput("the bag is not indexed (an interrupted recording?): run 'rosbag reindex' on it");
    if (index_pos < bag.end || index_pos > size_)
      fail(bag.pos, "index_pos " + std::to_string(index_pos) + " is outside the file");

    std::set<uint64_t> chunk_starts;
    std::set<uint32_t> conns, inner_conns;
    uint32_t chunk_infos = 0, index_conns = 0;
    // Message record offsets of the last uncompressed chunk, for its index records.
    std::set<uint32_t> last_chunk_messages;
    bool last_chunk_checkable = false;
    std::vector<std::pair<uint64_t, uint32_t>> index_refs;  // (record pos, conn) to check at the end
    std::vector<std::pair<uint64_t, uint32_t>> chunk_info_refs;
    bool met_index = false;
    for (uint64_t pos = bag.end; pos < size_;) {
      if (pos == index_pos) met_index = true;
      if (pos > index_pos && !met_index) fail(pos, "index_pos " + std::to_string(index_pos) + " is not a record start");
      const Record r = record(pos, size_);
      switch (r.op) {
        case 0x05: {  // chunk
          if (met_index) fail(pos, "a chunk inside the index section");
          const auto c = r.fields.find("compression");
          if (c == r.fields.end()) fail(pos, "chunk without 'compression'");
          const uint32_t usize = field32(r, "size");
          chunk_starts.insert(pos);
          last_chunk_messages.clear();
          last_chunk_checkable = c->second == "none";
          if (c->second == "none") {
            if (usize != r.data_len) fail(pos, "uncompressed chunk whose size field differs from its data length");
            // One read per chunk, not three per message; a chunk too large to
            // hold is left to rosbag (in the reader process).
            last_chunk_checkable = r.data_len <= kMaxChunkInMemory;
            const std::string chunk = last_chunk_checkable ? read_at(r.data_pos, r.data_len) : std::string();
            mem_ = &chunk;
            mem_base_ = r.data_pos;
            for (uint64_t p = r.data_pos; last_chunk_checkable && p < r.end;) {
              const Record in = record(p, r.end);
              if (in.op == 0x02) {
                inner_conns.insert(field32(in, "conn"));
                field64(in, "time");
                last_chunk_messages.insert(uint32_t(p - r.data_pos));
              } else if (in.op == 0x07) {
                inner_conns.insert(field32(in, "conn"));
                if (!in.fields.count("topic")) fail(p, "connection without 'topic'");
              } else {
                fail(p, "op " + std::to_string(in.op) + " inside a chunk");
              }
              p = in.end;
            }
            mem_ = nullptr;
          } else if (c->second != "bz2" && c->second != "lz4") {
            fail(pos, "unknown compression '" + c->second + "'");
          }
          break;
        }
        case 0x04: {  // index data of the previous chunk
          if (met_index || chunk_starts.empty()) fail(pos, "index data outside the chunk section");
          if (field32(r, "ver") != 1) fail(pos, "index data version is not 1");
          const uint32_t count = field32(r, "count");
          if (uint64_t(count) * 12 != r.data_len) fail(pos, "index data length is not 12 x its count");
          index_refs.emplace_back(pos, field32(r, "conn"));
          if (last_chunk_checkable) {
            const std::string d = read_at(r.data_pos, r.data_len);
            for (uint32_t k = 0; k < count; ++k)
              if (!last_chunk_messages.count(u32(d, 12 * k + 8)))
                fail(pos, "index entry " + std::to_string(k) + " points to no message in its chunk");
          }
          break;
        }
        case 0x07:  // connection
          if (!met_index) fail(pos, "a connection record outside a chunk before the index");
          conns.insert(field32(r, "conn"));
          if (!r.fields.count("topic")) fail(pos, "connection without 'topic'");
          ++index_conns;
          break;
        case 0x06: {  // chunk info
          if (!met_index) fail(pos, "chunk info before the index");
          if (field32(r, "ver") != 1) fail(pos, "chunk info version is not 1");
          const uint64_t chunk_pos = field64(r, "chunk_pos");
          field64(r, "start_time");
          field64(r, "end_time");
          const uint32_t count = field32(r, "count");
          if (uint64_t(count) * 8 != r.data_len) fail(pos, "chunk info length is not 8 x its count");
          if (!chunk_starts.count(chunk_pos))
            fail(pos, "chunk_pos " + std::to_string(chunk_pos) + " is not the start of a chunk");
          const std::string d = read_at(r.data_pos, r.data_len);
          for (uint32_t k = 0; k < count; ++k) chunk_info_refs.emplace_back(pos, u32(d, 8 * k));
          ++chunk_infos;
          break;
        }
        default:
          fail(pos, "unexpected op " + std::to_string(r.op));
      }
      pos = r.end;
    }
    if (!met_index && index_pos != size_) fail(index_pos, "index_pos is not a record start");
    if (index_conns != conn_count)
      throw BadInput("corrupted bag: the header announces " + std::to_string(conn_count) + " connections, the index holds " +
                     std::to_string(index_conns));
    if (chunk_infos != chunk_count)
      throw BadInput("corrupted bag: the header announces " + std::to_string(chunk_count) + " chunks, the index holds " +
                     std::to_string(chunk_infos));
    for (const auto& ref : index_refs)
      if (!conns.count(ref.second)) fail(ref.first, "index data of unknown connection " + std::to_string(ref.second));
    for (const auto& ref : chunk_info_refs)
      if (!conns.count(ref.second)) fail(ref.first, "chunk info names unknown connection " + std::to_string(ref.second));
    for (uint32_t c : inner_conns)
      if (!conns.count(c)) throw BadInput("corrupted bag: a chunk uses connection " + std::to_string(c) + ", unknown to the index");
  }

  int fd_;
  uint64_t size_;
  const std::string* mem_ = nullptr;  // the chunk being walked, read once
  uint64_t mem_base_ = 0;             // its offset in the file
};

// ------------------------------------------------------------------ reading
// Record tags on the pipe.
enum : char { kTagCommand = 'C', kTagTf = 'T', kTagSummary = 'S', kTagError = 'E' };

class PipeWriter {
 public:
  explicit PipeWriter(int fd) : fd_(fd) {}
  void u8(uint8_t v) { buf_.push_back(char(v)); }
  void u32(uint32_t v) { buf_.append(reinterpret_cast<const char*>(&v), 4); }
  void u64(uint64_t v) { buf_.append(reinterpret_cast<const char*>(&v), 8); }
  void time(const ros::Time& t) { u32(t.sec); u32(t.nsec); }
  void str(const std::string& s) { u32(uint32_t(s.size())); buf_.append(s); maybe_flush(); }
  template <class M>
  void msg(const M& m) {
    const uint32_t n = ros::serialization::serializationLength(m);
    std::vector<uint8_t> b(n);
    ros::serialization::OStream s(b.data(), n);
    ros::serialization::serialize(s, m);
    u32(n);
    buf_.append(reinterpret_cast<const char*>(b.data()), n);
    maybe_flush();
  }
  void flush() {
    std::size_t at = 0;
    while (at < buf_.size()) {
      const ssize_t w = ::write(fd_, buf_.data() + at, buf_.size() - at);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) ::_exit(3);  // the parent is gone
      at += std::size_t(w);
    }
    buf_.clear();
  }

 private:
  void maybe_flush() {
    if (buf_.size() > (1 << 16)) flush();
  }
  int fd_;
  std::string buf_;
};

class PipeReader {
 public:
  explicit PipeReader(const std::string& b) : b_(b) {}
  bool done() const { return at_ == b_.size(); }
  uint8_t u8() { need(1); return uint8_t(b_[at_++]); }
  uint32_t u32() { need(4); uint32_t v; std::memcpy(&v, b_.data() + at_, 4); at_ += 4; return v; }
  uint64_t u64() { need(8); uint64_t v; std::memcpy(&v, b_.data() + at_, 8); at_ += 8; return v; }
  ros::Time time() {
    const uint32_t s = u32(), ns = u32();
    if (ns >= 1000000000u) throw std::runtime_error("bag reader: bad time");
    return ros::Time(s, ns);
  }
  std::string str() { const uint32_t n = u32(); need(n); std::string s = b_.substr(at_, n); at_ += n; return s; }
  template <class M>
  M msg() {
    const uint32_t n = u32();
    need(n);
    M m;
    ros::serialization::IStream s(reinterpret_cast<uint8_t*>(const_cast<char*>(b_.data() + at_)), n);
    ros::serialization::deserialize(s, m);
    at_ += n;
    return m;
  }

 private:
  void need(std::size_t n) const {
    if (b_.size() - at_ < n) throw std::runtime_error("bag reader: truncated reply");
  }
  const std::string& b_;
  std::size_t at_ = 0;
};

// Address space the reader may use beyond what it has at the fork: rosbag
// allocates chunk and message buffers of the sizes the bag announces, so a
// corrupted length becomes an allocation failure, not an out-of-memory kill.
uint64_t reader_memory_budget(uint64_t file_size) { return (uint64_t(1) << 30) + 4 * file_size; }

[[noreturn]] void reader_child(int wfd, int in_fd, uint64_t size, const std::string& rosbag_path,
                               const ReadOptions& opt) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::signal(sig, SIG_DFL);
  struct rlimit core {0, 0};
  ::setrlimit(RLIMIT_CORE, &core);  // a crash here is expected on a bad bag: no core dump
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    unsigned long long pages = 0;
    if (std::fscanf(f, "%llu", &pages) == 1) {
      const uint64_t now = pages * uint64_t(::sysconf(_SC_PAGESIZE));
      struct rlimit as {};
      as.rlim_cur = as.rlim_max = rlim_t(now + reader_memory_budget(size));
      ::setrlimit(RLIMIT_AS, &as);
    }
    std::fclose(f);
  }
  PipeWriter w(wfd);
  auto error = [&](const std::string& why) {
    w.u8(kTagError);
    w.str(why);
    w.flush();
    ::_exit(0);
  };
  try {
    const std::string bad = StructureCheck(in_fd, size).run();
    if (!bad.empty()) error(bad);
    rosbag::Bag in;
    in.open(rosbag_path, rosbag::bagmode::Read);
    rosbag::View view(in);
    uint64_t count = 0, wrong = 0;
    ros::Time begin, end;
    for (const rosbag::MessageInstance& m : view) {
      const ros::Time t = m.getTime();
      if (t.nsec >= 1000000000u) error("corrupted bag: a receive time of " + m.getTopic() + " has nsec >= 1e9");
      if (count == 0 || t < begin) begin = t;
      if (count == 0 || t > end) end = t;
      ++count;
      const std::string& type = m.getDataType();
      if (!opt.tf && type == kTrajectoryType && (opt.topic.empty() || m.getTopic() == opt.topic)) {
        if (auto msg = m.instantiate<BucketTrajectory>()) {
          w.u8(kTagCommand);
          w.time(t);
          w.msg(*msg);
        } else {
          ++wrong;
        }
      } else if (opt.tf && type == kTfType) {
        if (auto msg = m.instantiate<tf2_msgs::TFMessage>()) {
          w.u8(kTagTf);
          w.u8(m.getTopic() == "/tf_static" ? 1 : 0);
          w.msg(*msg);
        } else {
          ++wrong;
        }
      }
    }
    w.u8(kTagSummary);
    w.u64(count);
    w.time(begin);
    w.time(end);
    w.u64(wrong);
    const auto conns = view.getConnections();
    w.u32(uint32_t(conns.size()));
    for (const rosbag::ConnectionInfo* c : conns) {
      w.str(c ? c->topic : "");
      w.str(c ? c->datatype : "");
    }
    w.flush();
  } catch (const std::bad_alloc&) {
    error("corrupted bag: reading it needs more than " + std::to_string(reader_memory_budget(size) >> 20) +
          " MiB (a corrupted length?)");
  } catch (const std::exception& e) {
    error(std::string("cannot read the bag: ") + e.what());
  } catch (...) {
    error("cannot read the bag: unknown error");
  }
  ::_exit(0);
}

}  // namespace

// Reads the bag open at in_fd in a child process; throws BadInput when the
// bag is corrupted, unreadable, or the reader crashes or times out.
BagContents read_bag(int in_fd, uint64_t size, const ReadOptions& opt) {
  // rosbag opens by path: the path of our own descriptor, so it reads the
  // very file checked here even if IN is replaced meanwhile.
  const std::string fd_path = "/proc/self/fd/" + std::to_string(in_fd);
  const std::string rosbag_path = ::access(fd_path.c_str(), R_OK) == 0 ? fd_path : opt.path;
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) throw std::runtime_error(std::string("pipe: ") + std::strerror(errno));
  std::cout.flush();
  std::cerr.flush();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::close(p[0]);
    reader_child(p[1], in_fd, size, rosbag_path, opt);
  }
  ::close(p[1]);
  std::string data;
  // Compressed chunks can expand far beyond the file: bound what is kept.
  const uint64_t max_reply = (uint64_t(1) << 30) + 64 * size;
  bool too_much = false;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(opt.timeout);
  bool timed_out = false;
  char buf[1 << 16];
  for (;;) {
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    struct pollfd pfd {p[0], POLLIN, 0};
    const int rc = ::poll(&pfd, 1, int(std::min(left * 1000.0 + 1.0, 1000.0)));
    if (rc < 0 && errno == EINTR) continue;
    if (rc <= 0) continue;
    const ssize_t n = ::read(p[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    if (data.size() + uint64_t(n) > max_reply) {
      too_much = true;
      break;
    }
    data.append(buf, std::size_t(n));
  }
  ::close(p[0]);
  if (timed_out || too_much) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (too_much)
    throw BadInput(opt.path + " holds more than " + std::to_string(max_reply >> 20) + " MiB of " +
                   (opt.tf ? "tf" : "trajectory") + " messages (a decompression bomb?)");
  if (timed_out)
    throw BadInput("reading " + opt.path + " took longer than --read-timeout " + num(opt.timeout) +
                   " s (a corrupted bag?)");
  if (WIFSIGNALED(status))
    throw BadInput("corrupted bag " + opt.path + " (the bag reader crashed with " + signal_name(WTERMSIG(status)) + ")");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw BadInput("cannot read " + opt.path + ": the bag reader failed (exit " + std::to_string(WEXITSTATUS(status)) + ")");

  BagContents c;
  PipeReader r(data);
  bool summary = false;
  while (!r.done()) {
    const char tag = char(r.u8());
    if (tag == kTagError) throw BadInput(opt.path + ": " + r.str());
    if (tag == kTagCommand) {
      const ros::Time t = r.time();
      c.commands.emplace_back(t, r.msg<BucketTrajectory>());
    } else if (tag == kTagTf) {
      const bool is_static = r.u8() != 0;
      for (const auto& t : r.msg<tf2_msgs::TFMessage>().transforms) c.transforms.emplace_back(is_static, t);
    } else if (tag == kTagSummary) {
      c.messages = r.u64();
      c.begin = r.time();
      c.end = r.time();
      c.wrong_definition = r.u64();
      const uint32_t n = r.u32();
      for (uint32_t k = 0; k < n; ++k) {
        std::string topic = r.str();
        c.connections.emplace_back(topic, r.str());
      }
      summary = true;
    } else {
      throw std::runtime_error("bag reader: unknown record");
    }
  }
  if (!summary) throw BadInput("cannot read " + opt.path + ": the bag reader ended without a result");
  return c;
}

// "/a (type), /b (type)", at most `limit` entries.
std::string topic_list(const BagContents& c, std::size_t limit) {
  std::set<std::pair<std::string, std::string>> seen(c.connections.begin(), c.connections.end());
  std::string s;
  std::size_t k = 0;
  for (const auto& tt : seen) {
    if (k++ == limit) {
      s += ", ...";
      break;
    }
    s += (s.empty() ? "" : ", ") + tt.first + " (" + tt.second + ")";
  }
  return s.empty() ? "none" : s;
}

// Why the bag gives no trajectory to replay.
std::string no_commands_reason(const BagContents& c, const std::string& topic) {
  std::string why;
  if (!topic.empty()) {
    std::set<std::string> types;
    for (const auto& tt : c.connections)
      if (tt.first == topic) types.insert(tt.second);
    if (types.empty()) {
      why = "no messages on topic " + topic;
    } else if (!types.count(kTrajectoryType)) {
      why = "topic " + topic + " carries " + *types.begin() + ", not " + kTrajectoryType;
    }
  }
  if (why.empty()) why = std::string("no ") + kTrajectoryType + " messages" + (topic.empty() ? "" : " on " + topic);
  if (c.wrong_definition > 0)
    why += " (" + std::to_string(c.wrong_definition) + " have the type's name but another definition, md5sum)";
  return why + "; the bag's topics: " + topic_list(c);
}

}  // namespace bag
}  // namespace loader_dem
