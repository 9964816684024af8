// Files from outside, read and written without following links, blocking on
// special files or leaving half-written results (POSIX).
//
// Reading: only a regular file is opened (O_NOFOLLOW | O_NONBLOCK, then
// fstat), up to a size limit, so a FIFO, a device, a directory or a symlink
// is refused at once instead of hanging or reading something else.
//
// Writing: AtomicFile writes into a temporary made with O_CREAT | O_EXCL |
// O_NOFOLLOW in the destination's own directory and renames it over the
// destination only on commit(), so a reader sees the old file or the whole
// new one, a pre-planted link at the temporary's name is never followed, and
// a failed or interrupted write leaves nothing behind (the temporaries of
// every open AtomicFile are removed on SIGINT / SIGTERM / SIGHUP once
// remove_temporaries_on_signals() has been called).
#pragma once

#include <cstddef>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>

namespace loader_dem {

class FileError : public std::runtime_error {
 public:
  enum class Kind { kNotFound, kNotRegular, kTooLarge, kUnreadable, kUnwritable, kBadName };
  FileError(Kind kind, const std::string& msg) : std::runtime_error(msg), kind_(kind) {}
  Kind kind() const { return kind_; }

 private:
  Kind kind_;
};

// Whether a symbolic link as the last component of a path is followed:
// kRefuse for names that come from a service or another program (a planted
// link must not redirect the read), kFollow for a path the user names
// directly (a scene file on the command line); either way the file read
// must be a regular file.
enum class Links { kRefuse, kFollow };

// The whole content of a regular file of at most max_bytes [bytes]. Refuses
// (FileError) anything that is not a regular file, larger files, and with
// Links::kRefuse a symlink as the last component, and a path holding a NUL
// byte (kBadName: the system would open the name up to it); never blocks
// on a FIFO.
std::string read_regular_file(const std::string& path, std::size_t max_bytes, Links links = Links::kRefuse);

// "" if `name` is a plain file name usable inside a configured folder, else
// why not: empty, absolute, containing '/', "." or "..", a NUL or a control
// character, or longer than 255 bytes.
std::string check_plain_name(const std::string& name);

// What is at `path` now, without following a last-component link.
enum class PathKind { kMissing, kRegular, kDirectory, kSymlink, kOther };
PathKind path_kind(const std::string& path);

// Identity of a file (device, inode), to tell whether two paths are one file.
bool same_file(const std::string& a, const std::string& b);

class AtomicFile {
 public:
  // Creates the temporary next to `path` (its folder must exist). Throws
  // FileError when the folder is not writable, or when `path` exists and is
  // not a regular file (a directory, device, FIFO or symlink is never
  // replaced).
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();  // removes the temporary unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& out();
  const std::string& path() const { return path_; }
  const std::string& temp_path() const { return temp_; }
  // Flushes, fsyncs and renames the temporary over `path`. Throws FileError
  // (and removes the temporary) when any of that fails.
  void commit();
  // Removes the temporary now; `path` is left as it was.
  void discard();

 private:
  struct Impl;
  std::string path_, temp_;
  std::unique_ptr<Impl> impl_;
  bool open_ = false;
};

// Installs handlers for SIGINT, SIGTERM and SIGHUP that remove the
// temporaries of every live AtomicFile and then end the process with the
// signal's usual status (128 + signal). Idempotent.
void remove_temporaries_on_signals();

}  // namespace loader_dem
