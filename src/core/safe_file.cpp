#include "loader_dem/safe_file.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <mutex>
#include <random>
#include <streambuf>

namespace loader_dem {

namespace {

std::string errno_text(int e) { return std::strerror(e); }

std::string dir_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string base_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// Temporaries to remove from a signal handler: fixed storage, no allocation.
constexpr int kSlots = 64;
constexpr std::size_t kSlotBytes = 4096;
char g_temp_paths[kSlots][kSlotBytes];
std::atomic<bool> g_temp_used[kSlots];
std::mutex g_slots_mutex;  // taken by the normal code only

int register_temp(const std::string& path) {
  if (path.size() >= kSlotBytes) return -1;
  std::lock_guard<std::mutex> lock(g_slots_mutex);
  for (int k = 0; k < kSlots; ++k) {
    if (g_temp_used[k].load()) continue;
    std::memcpy(g_temp_paths[k], path.c_str(), path.size() + 1);
    g_temp_used[k].store(true);
    return k;
  }
  return -1;
}

void unregister_temp(int slot) {
  if (slot >= 0) g_temp_used[slot].store(false);
}

extern "C" void remove_temporaries_and_die(int sig) {
  for (int k = 0; k < kSlots; ++k)
    if (g_temp_used[k].load()) ::unlink(g_temp_paths[k]);
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd) { setp(buf_, buf_ + sizeof buf_); }
  bool failed() const { return failed_; }

 protected:
  int_type overflow(int_type c) override {
    if (!flush_buffer()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return flush_buffer() ? 0 : -1; }

 private:
  bool flush_buffer() {
    const char* p = pbase();
    std::size_t n = std::size_t(pptr() - pbase());
    while (n > 0 && !failed_) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        failed_ = true;
        break;
      }
      p += w;
      n -= std::size_t(w);
    }
    setp(buf_, buf_ + sizeof buf_);
    return !failed_;
  }
  int fd_;
  bool failed_ = false;
  char buf_[1 << 16];
};

}  // namespace

std::string read_regular_file(const std::string& path, std::size_t max_bytes, Links links) {
  using K = FileError::Kind;
  // The system would read the name only up to the NUL: another file.
  if (path.find('\0') != std::string::npos) throw FileError(K::kBadName, "the path holds a NUL byte");
  const int nofollow = links == Links::kRefuse ? O_NOFOLLOW : 0;
  const int fd = ::open(path.c_str(), O_RDONLY | nofollow | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) throw FileError(K::kNotFound, "'" + path + "' does not exist");
    if (e == ELOOP) throw FileError(K::kNotRegular, "'" + path + "' is a symbolic link");
    throw FileError(K::kUnreadable, "cannot open '" + path + "': " + errno_text(e));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw FileError(K::kUnreadable, "cannot stat '" + path + "': " + errno_text(errno));
  if (!S_ISREG(st.st_mode)) throw FileError(K::kNotRegular, "'" + path + "' is not a regular file");
  if (std::size_t(st.st_size) > max_bytes)
    throw FileError(K::kTooLarge, "'" + path + "' is " + std::to_string(st.st_size) + " bytes, more than the " +
                                      std::to_string(max_bytes) + " allowed");
  std::string data;
  data.reserve(std::size_t(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileError(K::kUnreadable, "cannot read '" + path + "': " + errno_text(errno));
    }
    if (n == 0) break;
    if (data.size() + std::size_t(n) > max_bytes)  // grew while being read
      throw FileError(K::kTooLarge, "'" + path + "' is more than the " + std::to_string(max_bytes) +
                                        " bytes allowed");
    data.append(buf, std::size_t(n));
  }
  return data;
}

std::string check_plain_name(const std::string& name) {
  if (name.empty()) return "empty name";
  if (name.size() > 255) return "name longer than 255 bytes";
  if (name[0] == '/') return "absolute paths are not accepted, only a file name";
  if (name == "." || name == "..") return "'" + name + "' is not a file name";
  for (char c : name) {
    if (c == '/') return "a name may not contain '/' (no folders, no '..')";
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return "a name may not contain control characters";
  }
  return "";
}

PathKind path_kind(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return PathKind::kMissing;
  if (S_ISLNK(st.st_mode)) return PathKind::kSymlink;
  if (S_ISREG(st.st_mode)) return PathKind::kRegular;
  if (S_ISDIR(st.st_mode)) return PathKind::kDirectory;
  return PathKind::kOther;
}

bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {}, sb {};
  if (::stat(a.c_str(), &sa) != 0 || ::stat(b.c_str(), &sb) != 0) return false;
  return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

struct AtomicFile::Impl {
  int fd = -1;
  int slot = -1;
  FdBuf buf;
  std::ostream os;
  explicit Impl(int f) : fd(f), buf(f), os(&buf) {}
};

AtomicFile::AtomicFile(const std::string& path) : path_(path) {
  using K = FileError::Kind;
  if (path.find('\0') != std::string::npos) throw FileError(K::kBadName, "the path holds a NUL byte");
  const PathKind kind = path_kind(path);
  if (kind == PathKind::kDirectory) throw FileError(K::kUnwritable, "'" + path + "' is a directory");
  if (kind == PathKind::kSymlink) throw FileError(K::kUnwritable, "'" + path + "' is a symbolic link; not replaced");
  if (kind == PathKind::kOther) throw FileError(K::kUnwritable, "'" + path + "' is not a regular file; not replaced");
  const std::string dir = dir_of(path);
  std::random_device rd;
  int fd = -1;
  for (int attempt = 0; attempt < 16 && fd < 0; ++attempt) {
    char tag[17];
    std::snprintf(tag, sizeof tag, "%08x%08x", rd(), rd());
    temp_ = dir + "/." + base_of(path) + "." + tag + ".partial";
    fd = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && errno != EEXIST)
      throw FileError(K::kUnwritable, "cannot write in '" + dir + "': " + errno_text(errno));
  }
  if (fd < 0) throw FileError(K::kUnwritable, "cannot create a temporary file in '" + dir + "'");
  impl_ = std::make_unique<Impl>(fd);
  impl_->slot = register_temp(temp_);
  impl_->os.precision(9);
  open_ = true;
}

AtomicFile::~AtomicFile() { discard(); }

std::ostream& AtomicFile::out() { return impl_->os; }

void AtomicFile::discard() {
  if (!open_) return;
  ::close(impl_->fd);
  ::unlink(temp_.c_str());
  unregister_temp(impl_->slot);
  open_ = false;
}

void AtomicFile::commit() {
  using K = FileError::Kind;
  if (!open_) throw FileError(K::kUnwritable, "'" + path_ + "' was already committed or discarded");
  impl_->os.flush();
  const bool wrote = !impl_->buf.failed() && bool(impl_->os);
  const bool synced = wrote && ::fsync(impl_->fd) == 0;
  const int close_rc = ::close(impl_->fd);
  impl_->fd = -1;
  if (!wrote || !synced || close_rc != 0) {
    const int e = errno;
    ::unlink(temp_.c_str());
    unregister_temp(impl_->slot);
    open_ = false;
    throw FileError(K::kUnwritable, "write failed for '" + path_ + "': " + errno_text(e));
  }
  // The destination may have appeared since the constructor checked it.
  const PathKind kind = path_kind(path_);
  if (kind == PathKind::kDirectory || kind == PathKind::kSymlink || kind == PathKind::kOther ||
      ::rename(temp_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    ::unlink(temp_.c_str());
    unregister_temp(impl_->slot);
    open_ = false;
    throw FileError(K::kUnwritable, kind == PathKind::kMissing || kind == PathKind::kRegular
                                        ? "cannot move '" + temp_ + "' to '" + path_ + "': " + errno_text(e)
                                        : "'" + path_ + "' is not a regular file; not replaced");
  }
  unregister_temp(impl_->slot);
  open_ = false;
}

void remove_temporaries_on_signals() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa {};
    sa.sa_handler = remove_temporaries_and_die;
    sigemptyset(&sa.sa_mask);
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) ::sigaction(sig, &sa, nullptr);
  });
}

}  // namespace loader_dem
