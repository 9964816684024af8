// safe_file.h: only regular files are read (never a link, FIFO, device or
// directory, never past the size limit), names inside a configured folder are
// plain names, and AtomicFile replaces a file whole or not at all.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "loader_dem/safe_file.h"

namespace loader_dem {
namespace {

std::string fresh_dir(const char* name) {
  const std::string d = ::testing::TempDir() + "/safe_file_" + name + "_" + std::to_string(::getpid());
  std::string cmd = "rm -rf '" + d + "'";
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(::mkdir(d.c_str(), 0755), 0);
  return d;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

FileError::Kind read_error(const std::string& path, std::size_t limit = 1 << 20) {
  try {
    read_regular_file(path, limit);
  } catch (const FileError& e) {
    return e.kind();
  }
  ADD_FAILURE() << "no FileError for " << path;
  return FileError::Kind::kBadName;
}

TEST(SafeFile, ReadsARegularFileWhole) {
  const std::string d = fresh_dir("read");
  write_text(d + "/a.txt", "hello\nworld\n");
  EXPECT_EQ(read_regular_file(d + "/a.txt", 100), "hello\nworld\n");
  EXPECT_EQ(read_regular_file(d + "/a.txt", 12), "hello\nworld\n");  // limit is inclusive
}

TEST(SafeFile, RefusesLinksDirectoriesDevicesAndLargeFiles) {
  const std::string d = fresh_dir("refuse");
  write_text(d + "/a.txt", "0123456789");
  ASSERT_EQ(::symlink((d + "/a.txt").c_str(), (d + "/link").c_str()), 0);
  EXPECT_EQ(read_error(d + "/link"), FileError::Kind::kNotRegular);
  EXPECT_EQ(read_error(d), FileError::Kind::kNotRegular);
  EXPECT_EQ(read_error("/dev/zero"), FileError::Kind::kNotRegular);
  EXPECT_EQ(read_error(d + "/missing"), FileError::Kind::kNotFound);
  EXPECT_EQ(read_error(d + "/a.txt", 9), FileError::Kind::kTooLarge);
}

// A NUL ends the name for the system: "a.txt\0junk" would open a.txt.
TEST(SafeFile, PathWithANulIsRefused) {
  const std::string d = fresh_dir("nul");
  write_text(d + "/a.txt", "0123456789");
  const std::string nul = d + "/a.txt" + std::string(1, '\0') + "junk";
  EXPECT_EQ(read_error(nul), FileError::Kind::kBadName);
  try {
    AtomicFile f(nul);
    ADD_FAILURE() << "AtomicFile accepted a path with a NUL";
  } catch (const FileError& e) {
    EXPECT_EQ(e.kind(), FileError::Kind::kBadName) << e.what();
  }
  EXPECT_EQ(read_regular_file(d + "/a.txt", 100), "0123456789");
}

// /proc/self/mem is a regular file that cannot be read from its start: an error, not a crash or a hang.
TEST(SafeFile, ProcSelfMemIsAnError) {
  EXPECT_EQ(read_error("/proc/self/mem"), FileError::Kind::kUnreadable);
}

TEST(SafeFile, LinksFollowedOnlyWhenAskedAndOnlyToRegularFiles) {
  const std::string d = fresh_dir("follow");
  write_text(d + "/a.txt", "abc");
  ASSERT_EQ(::mkfifo((d + "/pipe").c_str(), 0644), 0);
  ASSERT_EQ(::symlink((d + "/a.txt").c_str(), (d + "/link").c_str()), 0);
  ASSERT_EQ(::symlink((d + "/pipe").c_str(), (d + "/link_pipe").c_str()), 0);
  ASSERT_EQ(::symlink("/dev/zero", (d + "/link_dev").c_str()), 0);
  EXPECT_EQ(read_regular_file(d + "/link", 100, Links::kFollow), "abc");
  EXPECT_EQ(read_error(d + "/link"), FileError::Kind::kNotRegular);  // kRefuse is the default
  for (const char* n : {"/link_pipe", "/link_dev"}) {
    try {
      read_regular_file(d + n, 100, Links::kFollow);
      ADD_FAILURE() << n << " was read";
    } catch (const FileError& e) {
      EXPECT_EQ(e.kind(), FileError::Kind::kNotRegular) << n;
    }
  }
}

TEST(SafeFile, FifoIsRefusedWithoutBlocking) {
  const std::string d = fresh_dir("fifo");
  ASSERT_EQ(::mkfifo((d + "/pipe").c_str(), 0644), 0);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(read_error(d + "/pipe"), FileError::Kind::kNotRegular);
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
}

TEST(SafeFile, PlainNames) {
  EXPECT_EQ(check_plain_name("pile_3s.ckp"), "");
  EXPECT_EQ(check_plain_name("a b-c.1"), "");
  for (const char* bad : {"", ".", "..", "/etc/passwd", "../x", "a/b", "x/..", "a\nb"})
    EXPECT_NE(check_plain_name(bad), "") << bad;
  EXPECT_NE(check_plain_name(std::string(256, 'a')), "");
}

TEST(SafeFile, AtomicFileReplacesOnCommitOnly) {
  const std::string d = fresh_dir("atomic");
  const std::string p = d + "/out.csv";
  write_text(p, "old\n");
  {
    AtomicFile f(p);
    f.out() << "new\n";
    EXPECT_EQ(read_regular_file(p, 100), "old\n");  // untouched until commit
    f.commit();
  }
  EXPECT_EQ(read_regular_file(p, 100), "new\n");
  std::string temp;
  {
    AtomicFile f(p);
    temp = f.temp_path();
    f.out() << "abandoned\n";
    EXPECT_EQ(path_kind(temp), PathKind::kRegular);
  }  // not committed: the temporary goes, the file stays
  EXPECT_EQ(path_kind(temp), PathKind::kMissing);
  EXPECT_EQ(read_regular_file(p, 100), "new\n");
}

TEST(SafeFile, AtomicFileNeverReplacesLinksOrSpecialFiles) {
  const std::string d = fresh_dir("special");
  write_text(d + "/target", "keep\n");
  ASSERT_EQ(::symlink((d + "/target").c_str(), (d + "/link").c_str()), 0);
  ASSERT_EQ(::mkfifo((d + "/pipe").c_str(), 0644), 0);
  for (const std::string& p : {d + "/link", d + "/pipe", d, std::string("/dev/null")})
    EXPECT_THROW(AtomicFile{p}, FileError) << p;
  EXPECT_EQ(read_regular_file(d + "/target", 100), "keep\n");
  EXPECT_EQ(path_kind(d + "/link"), PathKind::kSymlink);
  EXPECT_THROW(AtomicFile{d + "/no_such_folder/x"}, FileError);
}

TEST(SafeFile, SameFileByInode) {
  const std::string d = fresh_dir("same");
  write_text(d + "/a", "x");
  write_text(d + "/b", "x");
  ASSERT_EQ(::link((d + "/a").c_str(), (d + "/hard").c_str()), 0);
  EXPECT_TRUE(same_file(d + "/a", d + "/a"));
  EXPECT_TRUE(same_file(d + "/a", d + "/./a"));
  EXPECT_TRUE(same_file(d + "/a", d + "/hard"));
  EXPECT_FALSE(same_file(d + "/a", d + "/b"));
  EXPECT_FALSE(same_file(d + "/a", d + "/missing"));
}

}  // namespace
}  // namespace loader_dem
